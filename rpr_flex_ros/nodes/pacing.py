"""Wall-clock pacing of the simulation loop at a real-time factor that may change while it runs.

Sample k is due at wall + (k - k_a) / (rate rtf) from an anchor (wall, k_a) taken when the
factor last changed or pacing last resumed (release: paused, stepped or reset), so a new
factor or a play acts from the next sample on (no catch-up burst and no stall for the
samples already published). A factor that changes while a sample waits acts at once: the
wait looks at it every POLL s and re-anchors (a sample due in 1000 s at 1e-6 is due in
1 ms once the factor is 1 again). No rclpy here.
"""
from __future__ import annotations

import time

from .stop import POLL

# The fastest pace asked for (sim s per wall s): at 1 kHz output a sample every microsecond,
# beyond which no loop paces anything; 0 (unpaced) is the way to ask for more.
MAX_REAL_TIME_FACTOR = 1000.0


class Pacer:
    """Wall-clock pacing of the samples at real_time_factor rtf (0: unpaced), re-anchored when rtf
    changes."""
    def __init__(self, rate: float, rtf: float) -> None:
        self.rate = rate
        self.rtf = rtf          # target; set from another thread (a parameter callback)
        self._anchor = None     # (wall s, sample index, rtf) of the current pace

    def start(self, k: int = 0) -> None:
        """Sample k is published now: later samples are paced from here."""
        self._anchor = (time.monotonic(), k, self.rtf)

    def release(self) -> None:
        """Not paced now (paused, stepped, reset): the next wait paces from its sample."""
        self._anchor = None

    def wait(self, k: int, stop) -> None:
        """Sleep until sample k is due (at once for rtf 0), or a stop is requested."""
        if self._anchor is None:
            self.start(k - 1)
        while not stop.requested:
            wall, k_a, rtf = self._anchor
            if rtf != self.rtf:  # changed: re-anchor at the previous sample, due now
                self.start(k - 1)
                continue
            if rtf <= 0:
                return
            left = wall + (k - k_a) / self.rate / rtf - time.monotonic()
            if left <= 0:
                return
            time.sleep(min(left, POLL))
