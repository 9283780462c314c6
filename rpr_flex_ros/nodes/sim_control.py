"""Play, pause, step and reset of the simulation (no rclpy here).

Requests come from the service and action callbacks (the spinner thread) and are taken by
the simulation loop (the main thread) between two samples; a request returns once the loop
has done it. The states and their numbers are those of ROS 2 Simulation Interfaces'
SimulationState: STOPPED is paused and reset to t = 0, QUITTING is the node ending.
"""
from __future__ import annotations

import threading
from typing import Callable

from .stop import POLL

STOPPED, PLAYING, PAUSED, QUITTING = 0, 1, 2, 3
NAMES = {STOPPED: "stopped", PLAYING: "playing", PAUSED: "paused", QUITTING: "quitting"}

# outcome of a request: (code, message)
OK, ALREADY, INCORRECT, FAILED, UNSUPPORTED = "ok", "already", "incorrect", "failed", "unsupported"

ADVANCE, RESET = "advance", "reset"  # what the loop is told to do next


class Control:
    """The simulation state and the requests on it. on_change(state) is called on every
    change (the node publishes the latched state topic from it)."""

    def __init__(self, paused: bool, on_change: Callable[[int], None]) -> None:
        self._cv = threading.Condition()
        self._state = PAUSED if paused else PLAYING
        self._granted = 0        # steps granted while paused, not yet done by the loop
        self._stepping = False   # a step request (service or action) is running
        self._reset = False      # a reset asked for, not yet done
        self._quit = False
        self._on_change = on_change
        on_change(self._state)

    @property
    def state(self) -> int:
        """The current state (PLAYING, PAUSED, ...)."""
        return self._state

    @property
    def interrupted(self) -> bool:
        """A reset or quit is asked for: a wait of the loop within a sample (lockstep's for
        its command) gives way, and the loop's next take() does it."""
        return self._reset or self._quit

    def _set(self, state: int) -> None:
        if state != self._state:
            self._state = state
            self._on_change(state)
        self._cv.notify_all()

    # ------------------------------------------------------------- requests (any thread)

    def set_state(self, target: int) -> tuple[str, str]:
        """SetSimulationState: PLAYING, PAUSED, STOPPED (pause + reset) or QUITTING."""
        with self._cv:
            now = self._state
            if now == QUITTING:
                return INCORRECT, "the simulation is ending"
            if target == now:
                return ALREADY, f"already {NAMES[now]}"
            if target in (PLAYING, PAUSED):
                self._set(target)
                return OK, ""
            if target == QUITTING:
                self._quit = True
                self._cv.notify_all()
                return OK, ""
            if target == STOPPED:
                self._reset = True
                self._set(STOPPED)
                return self._await(lambda: not self._reset, "reset")
            return UNSUPPORTED, f"state {target} is not one this simulator has (no worlds)"

    def reset(self) -> tuple[str, str]:
        """Back to the initial state at t = 0; playing or paused stays as it was."""
        with self._cv:
            if self._state == QUITTING:
                return INCORRECT, "the simulation is ending"
            self._reset = True
            self._cv.notify_all()
            return self._await(lambda: not self._reset, "reset")

    def step(self, steps: int, progress: Callable[[int], None] | None = None,
             cancelled: Callable[[], bool] = lambda: False) -> tuple[str, str, int]:
        """Advance `steps` samples while paused (one at a time: progress(done) after each, a
        cancel between two); -> (code, message, steps done). The state stays paused."""
        with self._cv:
            if self._state not in (PAUSED, STOPPED):
                return FAILED, f"stepping needs a paused simulation; it is {NAMES[self._state]}", 0
            if self._stepping:
                return FAILED, "another step request is running", 0
            self._stepping = True
        done = 0
        try:
            while done < steps and not cancelled():
                with self._cv:
                    if self._state not in (PAUSED, STOPPED):
                        now = "ended" if self._state == QUITTING else NAMES[self._state]
                        return FAILED, f"the simulation {now} after {done} steps", done
                    self._granted = 1
                    self._set(PAUSED)  # a stopped simulation stepped is paused at t > 0
                    code, message = self._await(lambda: self._granted == 0, "step")
                if code != OK:
                    return code, message, done
                done += 1
                if progress is not None:
                    progress(done)
            return OK, "" if done == steps else f"cancelled after {done} steps", done
        finally:
            with self._cv:
                self._stepping = False
                self._granted = 0

    def _await(self, finished: Callable[[], bool], what: str) -> tuple[str, str]:
        """Wait (lock held) until the loop has done a request, or has ended."""
        while not finished():
            if self._state == QUITTING:
                return FAILED, f"the simulation ended before the {what} was done"
            self._cv.wait(POLL)
        return OK, ""

    # ----------------------------------------------------------------- the loop (main thread)

    def take(self, stopped: Callable[[], bool]) -> tuple[str | None, bool]:
        """What the loop does next: (RESET | ADVANCE, paced) or (None, _) to end. Blocks while
        paused with no step granted; paced: the advance is playing (not a step)."""
        with self._cv:
            while True:
                if stopped() or self._quit:
                    return None, False
                if self._reset:
                    return RESET, False
                if self._state == PLAYING:
                    return ADVANCE, True
                if self._granted:
                    return ADVANCE, False
                self._cv.wait(POLL)

    def advanced(self) -> None:
        """One sample done (a granted step is then complete)."""
        with self._cv:
            if self._granted:
                self._granted = 0
                self._cv.notify_all()

    def restarted(self) -> None:
        """The loop is back at t = 0."""
        with self._cv:
            self._reset = False
            self._cv.notify_all()

    def end(self) -> None:
        """The loop has ended (duration, stop, quit or fault): requests fail from here on."""
        with self._cv:
            self._set(QUITTING)
