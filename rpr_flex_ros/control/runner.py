"""A configured controller plugin run sample by sample, guarded: what every loop that runs
a plugin calls (the offline closed loop, controller_node, the simulator's own loop).

Each update's result is checked (one effort per actuated joint, all finite); an exception,
a wrong length or a non-finite effort becomes one ControllerError line naming the plugin,
the sample and what is wrong (the traceback goes to the debug log only). Each update is
timed (wall clock: the deadline is real time): the latency figures (median, p99 over the
last LATENCY_WINDOW samples) and the deadline misses (an update longer than its sample
period) are there for the loop's diagnostics, and a plugin too slow for real time is said
once, with how much. A watchdog thread,
outside the loop's, ends a run whose update has not returned after `timeout` s: such an
update cannot be interrupted from another thread, so the watchdog reports it and ends the
process (exit 2) unless the loop gives it another way out (`expire`).
"""
from __future__ import annotations

import logging
import os
import sys
import threading
import time

import numpy as np

from . import UPDATE_TIMEOUT
from ..errors import ControllerError
from ..model.trajectory import Plan
from .loading import debug_traceback
from .plugin import Plugin, State

LATENCY_WINDOW = 4096   # samples the latency figures are taken over (memory bounded)
WATCH_POLL = 0.05       # s between two looks of the watchdog
EXIT_ERROR = 2


def exit_at_once(message: str) -> None:
    """The watchdog's default way out: the message on stderr, then exit 2 at once."""
    sys.stderr.write(f"error: {message}\n")
    sys.stderr.flush()
    os._exit(EXIT_ERROR)


class Watchdog:
    """A daemon thread that calls expire(message) once when an update armed by arm() has
    not been disarmed within timeout s (wall clock)."""

    def __init__(self, name: str, timeout: float, expire=exit_at_once) -> None:
        self.name, self.timeout, self.expire = name, timeout, expire
        self.armed: tuple[float, float] | None = None  # (t of the sample, monotonic start)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="watchdog", daemon=True)
        self._thread.start()

    def arm(self, t: float) -> None:
        """An update for the sample at t begins now."""
        self.armed = (t, time.monotonic())  # one reference: read whole by the watchdog

    def disarm(self) -> None:
        """The update ended in time."""
        self.armed = None

    def _watch(self) -> None:
        poll = min(WATCH_POLL, self.timeout / 4)
        while not self._stop.wait(poll):
            armed = self.armed
            if armed is not None and time.monotonic() - armed[1] > self.timeout:
                self.expire(f"controller {self.name}: update at t = {armed[0]:g} s has not "
                            f"returned after {self.timeout:g} s (update timeout): the run "
                            "ends here")
                return

    def close(self) -> None:
        """Stop the watching thread."""
        self._stop.set()


class Runner:
    """plugin (configured) behind checks, timing and a watchdog; call with (t, State) for
    the efforts of the sample (description.actuated order). A deadline miss (an update
    longer than its sample) is counted; said once, with how much, when the updates of the
    last second of samples took longer than that second: a single slow sample (pd and tip
    compute their reference a block at a time) is no reason to warn, a plugin that cannot
    keep up is. real_time False (a loop not paced by the wall clock: offline): never said."""

    def __init__(self, plugin: Plugin, name: str, *, timeout: float = UPDATE_TIMEOUT,
                 log=None, expire=exit_at_once, real_time: bool = True) -> None:
        d = plugin.description
        self.plugin, self.name = plugin, name
        self.names, self.period = d.actuated, d.period
        self.log = log or logging.getLogger(__name__)
        self.latencies = np.zeros(LATENCY_WINDOW)
        self.samples = self.misses = 0
        self.worst = 0.0  # s: the longest update
        # the updates of the last second (at most LATENCY_WINDOW) and their total time
        self.window = max(1, min(round(d.rate), LATENCY_WINDOW))
        self.window_sum = 0.0
        self.real_time, self.said = real_time, False
        self.watchdog = Watchdog(name, timeout, expire) if timeout > 0 else None

    @property
    def reads(self) -> frozenset:
        """The kinds of State the plugin reads."""
        return self.plugin.reads

    def __call__(self, t: float, state: State) -> np.ndarray:
        """The plugin's efforts for the sample at t, checked, timed and watched."""
        watchdog, start = self.watchdog, time.perf_counter()
        if watchdog is not None:
            watchdog.arm(t)
        try:
            u = np.asarray(self.plugin.update(t, state), dtype=float)
        except (Exception, SystemExit) as exc:  # whatever a plugin raises: one line
            raise self._error(f"update at t = {t:g} s", exc) from None
        finally:
            if watchdog is not None:
                watchdog.disarm()
        self._time(t, time.perf_counter() - start)
        if u.shape != (len(self.names),):
            raise ControllerError(f"controller {self.name}: update at t = {t:g} s returned "
                                  f"{u.size} value(s) of shape {u.shape}, expected "
                                  f"{len(self.names)} efforts ({', '.join(self.names)})")
        bad = np.flatnonzero(~np.isfinite(u))
        if bad.size:
            raise ControllerError(f"controller {self.name}: update at t = {t:g} s returned "
                                  f"{self.names[bad[0]]} = {u[bad[0]]}: efforts must be finite")
        return u

    def _time(self, t: float, elapsed: float) -> None:
        slot = self.samples % LATENCY_WINDOW
        if self.samples >= self.window:  # the update leaving the last second's window
            self.window_sum -= self.latencies[(self.samples - self.window) % LATENCY_WINDOW]
        self.latencies[slot] = elapsed
        self.window_sum += elapsed
        self.samples += 1
        self.worst = max(self.worst, elapsed)
        self.misses += elapsed > self.period
        if (self.real_time and not self.said and self.samples >= self.window
                and self.window_sum > self.window * self.period):
            self.said = True
            ratio = self.window_sum / (self.window * self.period)
            self.log.warning(
                f"controller {self.name}: its last {self.window} updates (to t = {t:g} s) "
                f"took {self.window_sum / self.window * 1e3:.3g} ms each on average, "
                f"{ratio:.3g} times the {self.period * 1e3:.3g} ms sample: this loop cannot "
                "run in real time (said once)")

    def figures(self) -> dict[str, float]:
        """Latency median and p99 (ms, over the last LATENCY_WINDOW updates), worst (ms),
        deadline misses and updates so far."""
        recent = self.latencies[:min(self.samples, LATENCY_WINDOW)]
        median, p99 = (np.percentile(recent, [50, 99]) * 1e3 if recent.size else (0.0, 0.0))
        return {"latency_median_ms": float(median), "latency_p99_ms": float(p99),
                "latency_worst_ms": self.worst * 1e3, "deadline_misses": self.misses,
                "updates": self.samples}

    def reset(self) -> None:
        """The plugin's reset, a failure of it reported as the plugin's."""
        try:
            self.plugin.reset()
        except (Exception, SystemExit) as exc:
            raise self._error("reset", exc) from None

    def follow(self, plan: Plan) -> None:
        """The plugin's follow(plan), a failure of it reported as the plugin's."""
        try:
            self.plugin.follow(plan)
        except (Exception, SystemExit) as exc:
            raise self._error("follow (a trajectory change)", exc) from None

    def retune(self, gains) -> None:
        """The plugin's retune(gains), a failure of it reported as the plugin's."""
        try:
            self.plugin.retune(gains)
        except (Exception, SystemExit) as exc:
            raise self._error("retune (a live gain change)", exc) from None

    def _error(self, what: str, exc: BaseException) -> ControllerError:
        debug_traceback(self.log, f"controller {self.name}: {what}", exc)
        return ControllerError(f"controller {self.name}: {what} raised "
                               f"{type(exc).__name__}: {exc}")

    def close(self) -> None:
        """Stop the watchdog."""
        if self.watchdog is not None:
            self.watchdog.close()
