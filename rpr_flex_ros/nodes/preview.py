"""The moving-constraint preview received from /rpr/actuator_command, indexed by sim time.

Filled from the subscription thread, read by the simulation loop, which waits while the
preview does not yet reach the time it needs. A point at exactly the needed time is used
as it is (then a topic run equals the built-in run); between points the quintic Hermite
interpolant of the model (matching pos, vel, acc at both ends) is used, never across a gap
between two previews (a time is covered only inside the span of a preview received). No
rclpy here.
"""
from __future__ import annotations

import bisect
import hashlib
import json
import threading

import numpy as np

from ..model.trajectory import drive_eval, hermite
from .messages import NS


def _digest(value) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:12]


def identity(m) -> tuple[str, str]:
    """(kinematics, trajectory) digests of a Manipulator: what a preview was computed from.
    The kinematics (chains, platform, driven chain) must be the simulator's own; the
    trajectory (Eq 22 after the node's radius/frequency/... parameters) tells a bag's reader
    which circle was sent."""
    d = m.to_dict()
    return (_digest([d["chains"], d["platform"], d["driven_chain"]]),
            _digest(d["trajectory"]))


class Preview:
    """The drive preview points the simulator has received (/rpr/actuator_command), by time."""
    def __init__(self) -> None:
        self._times: list[int] = []  # ns, sorted
        self._samples: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._spans: list[tuple[int, int]] = []  # (first, last) ns of each preview held
        self._changed = threading.Condition()

    def add(self, times_ns, pos, vel, acc) -> None:
        """Store points; a point already held (overlapping previews) is replaced."""
        with self._changed:
            for t, p, v, a in zip(times_ns, pos, vel, acc):
                t = int(t)
                if t not in self._samples:
                    bisect.insort(self._times, t)
                self._samples[t] = (np.array(p, float), np.array(v, float), np.array(a, float))
            if len(times_ns):
                self._spans.append((int(min(times_ns)), int(max(times_ns))))
            self._changed.notify_all()

    def snapshot(self) -> tuple:
        """What is held now, for restore (the points are never changed in place)."""
        with self._changed:
            return list(self._times), dict(self._samples), list(self._spans)

    def restore(self, held: tuple) -> None:
        """Hold exactly what snapshot returned (a reset: the preview of t = 0 again)."""
        with self._changed:
            times, samples, spans = held
            self._times, self._samples, self._spans = list(times), dict(samples), list(spans)
            self._changed.notify_all()

    def span_ns(self) -> tuple[int, int] | None:
        """First and last time held (ns), or None."""
        with self._changed:
            return (self._times[0], self._times[-1]) if self._times else None

    def wait(self, t_ns: int, timeout: float):
        """(pos, vel, acc) at t_ns, waiting up to timeout (s) for it to arrive; else None."""
        with self._changed:
            self._changed.wait_for(lambda: self._covers(t_ns), timeout)
            return self._at(t_ns) if self._covers(t_ns) else None

    def discard_before(self, t_ns: int) -> None:
        """Forget points older than the last one at or before t_ns (no longer needed)."""
        with self._changed:
            keep = max(bisect.bisect_right(self._times, t_ns) - 1, 0)
            for t in self._times[:keep]:
                del self._samples[t]
            del self._times[:keep]
            first = self._times[0] if self._times else t_ns
            self._spans = [(max(lo, first), hi) for lo, hi in self._spans if hi >= first]

    def covers(self, t_ns: int) -> bool:
        """Whether the points held cover t_ns."""
        with self._changed:
            return self._covers(t_ns)

    def _covers(self, t_ns: int) -> bool:
        return any(first <= t_ns <= last for first, last in self._spans)

    def _at(self, t_ns: int):
        if t_ns in self._samples:
            return self._samples[t_ns]
        j = bisect.bisect_right(self._times, t_ns)
        t0, t1 = self._times[j - 1], self._times[j]
        coefficients, out = np.empty((3, 6)), np.empty((3, 3))
        hermite((t1 - t0) / NS, np.array(self._samples[t0]), np.array(self._samples[t1]),
                coefficients)
        drive_eval(coefficients, (t_ns - t0) / NS, out)
        return out[0], out[1], out[2]
