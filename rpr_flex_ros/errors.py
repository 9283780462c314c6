"""The one exception module: every error a user can cause names the value and the limit."""


class RprFlexError(Exception):
    """Base of all errors this package raises on purpose (CLI exit code 2)."""


class ParameterError(RprFlexError):
    """A configuration value is unknown, of the wrong type, or out of its range."""


class WorkspaceError(RprFlexError):
    """A trajectory asks a chain for a stroke outside 0 <= rho_i <= l."""


class IntegrationError(RprFlexError):
    """The integration failed: non-finite state, constraint drift, or a chain left its stroke."""


class PeerError(RprFlexError):
    """A peer a running pipeline needs went silent for peer_timeout (names the topic)."""


class BagError(RprFlexError):
    """A bag cannot be written, read or analysed: names the file and what is wrong."""
