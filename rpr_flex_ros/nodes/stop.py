"""The stop flag of the node processes, importable before rclpy (no heavy imports here)."""
from __future__ import annotations

import signal

POLL = 0.05  # s, longest any wait of a node goes without looking at its stop flag


class Stop:
    """Set by SIGINT / SIGTERM (handlers installed on creation); polled by the node loops."""

    def __init__(self) -> None:
        self.requested = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum, frame) -> None:
        self.requested = True

    @staticmethod
    def ignore() -> None:
        """Once the node has shut down: ignore further SIGINT / SIGTERM. The interpreter's
        finalisation resets a Python handler to the default (death by the signal, exit -2)
        but leaves SIG_IGN, so a Ctrl-C during the exit cannot change the exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
