"""The one wait of the nodes' loops: until something is there, with a hint now and then and a
peer timeout. No rclpy here.

Every wait of a loop for a peer (subscribers before t = 0, a trajectory node's preview, a
lockstep controller and each of its commands) is this: try, log a hint at once (or first
after NOTICE s) and every NOTICE s after, end with one PeerError line once the peer has been
silent for its timeout, and give way at once to a stop (or to whatever else ends the wait:
a reset or quit of the simulation).
"""
from __future__ import annotations

import time
from typing import Callable, TypeVar

from ..errors import PeerError
from .stop import POLL

NOTICE = 5.0  # s of waiting between two log lines about it

T = TypeVar("T")


def wait(attempt: Callable[[float], T | None], halted: Callable[[], bool], log,
         hint: Callable[[bool], str], *, hint_at_once: bool = True, timeout: float = 0.0,
         expired: Callable[[], str] = lambda: "", absent: Callable[[], bool] = lambda: False,
         gone: Callable[[], str | None] = lambda: None) -> T | None:
    """attempt(0), then attempt(POLL) until it returns something else than None (it may
    block up to the time given for it) -> that; None once halted() is true. hint(again) is
    logged (log: a logger's info) at once (hint_at_once) or after NOTICE s, then every
    NOTICE s; after timeout s (0 = never) without success, PeerError(expired()). absent()
    true: the peer waited for is not there yet, and the timeout counts from when it last
    was not; gone() -> a reason: the peer has left for good, PeerError(reason) at once."""
    start = silent_since = time.monotonic()
    next_hint, again = (0.0 if hint_at_once else NOTICE), False
    value = attempt(0.0)
    while value is None:
        if halted():
            return None
        now = time.monotonic()
        if now - start >= next_hint:
            log(hint(again))
            again, next_hint = True, ((now - start) // NOTICE + 1) * NOTICE
        if absent():
            silent_since = now
        if timeout > 0 and now - silent_since > timeout:
            raise PeerError(expired())
        if (reason := gone()) is not None:
            raise PeerError(reason)
        value = attempt(POLL)
    return value


def polled(ready: Callable[[], bool]) -> Callable[[float], bool | None]:
    """An attempt for wait() of a condition with no wait of its own: True when ready(),
    else None after sleeping the time given."""
    def attempt(timeout: float) -> bool | None:
        if ready():
            return True
        time.sleep(timeout)
        return None
    return attempt
