"""The one exception module: every error a user can cause names the value and the limit."""


class RprFlexError(Exception):
    """Base of all errors this package raises on purpose (CLI exit code 2)."""


class ParameterError(RprFlexError):
    """A configuration value is unknown, of the wrong type, or out of its range."""


class WorkspaceError(RprFlexError):
    """A trajectory asks a chain for a stroke outside 0 <= rho_i <= l."""


class IntegrationError(RprFlexError):
    """The integration failed: non-finite state, constraint drift, or a chain left its stroke."""


class StrokeError(IntegrationError):
    """Chain `chain` (1-based) left its stroke after sim time t (s): rho (m) beyond limit (m,
    0 or the link length l), `past` = how far (m). Re-raised with a longer message alone
    (type(exc)(text), as the commands do), the figures are NaN."""

    def __init__(self, message: str, chain: int = 0, t: float = float("nan"),
                 rho: float = float("nan"), limit: float = float("nan")):
        super().__init__(message)
        self.chain, self.t, self.rho, self.limit = chain, t, rho, limit
        self.past = abs(rho - limit)


class PeerError(RprFlexError):
    """A peer a running pipeline needs went silent for peer_timeout (names the topic)."""


class ControllerError(RprFlexError):
    """A controller plugin cannot be loaded or configured, or one of its updates failed
    (raised, returned a wrong length or a non-finite effort, or ran past its watchdog)."""


class BagError(RprFlexError):
    """A bag cannot be written, read or analysed: names the file and what is wrong."""


class OutputError(RprFlexError):
    """An output file cannot be written: names the path and the reason."""


QUOTE_CHARS = 80  # at most this much of a value is quoted in a message


def quote(value) -> str:
    """repr of a value for an error message, bounded in time and length: a hostile file's
    value (a YAML alias bomb, a megabyte string) is quoted by its first QUOTE_CHARS."""
    import reprlib
    r = reprlib.Repr()
    r.maxlevel, r.maxdict = 3, 4
    r.maxlist = r.maxtuple = r.maxset = r.maxfrozenset = r.maxdeque = r.maxarray = 6
    r.maxlong = r.maxstring = r.maxother = QUOTE_CHARS
    text = r.repr(value)
    return text if len(text) <= QUOTE_CHARS else text[:QUOTE_CHARS - 3] + "..."
