"""Play, pause, step and reset of the simulation (no rclpy here).

Requests come from the simulator's services and action (sim_services) and are done by the
simulation loop (the main thread) between two samples. No request blocks its caller: each
ends with done((code, message)) (a step's with the steps done too), called once, at once
where it can be answered at once, else by the loop when it has done it (or has ended), so no
thread is held while the loop works (issue 17: eight blocking reset calls held the eight
executor threads the pipeline needed). done runs outside the lock. The states and their
numbers are those of ROS 2 Simulation Interfaces' SimulationState: STOPPED is paused and
reset to t = 0, QUITTING is the node ending.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Callable

from .stop import POLL

STOPPED, PLAYING, PAUSED, QUITTING = 0, 1, 2, 3
NAMES = {STOPPED: "stopped", PLAYING: "playing", PAUSED: "paused", QUITTING: "quitting"}

# outcome of a request: (code, message)
OK, ALREADY, INCORRECT, FAILED, UNSUPPORTED = "ok", "already", "incorrect", "failed", "unsupported"

ADVANCE, RESET = "advance", "reset"  # what the loop is told to do next

Done = Callable[[tuple], None]


@dataclass
class _Step:
    """A step request: `steps` samples, one at a time, while paused."""
    steps: int
    done: Done
    progress: Callable[[int], None] | None
    cancelled: Callable[[], bool]
    count: int = 0          # samples done
    granted: bool = False   # the loop is doing one


class Control:
    """The simulation state and the requests on it. on_change(state) is called on every
    change (the node publishes the latched state topic from it)."""

    def __init__(self, paused: bool, on_change: Callable[[int], None]) -> None:
        self._cv = threading.Condition()
        self._state = PAUSED if paused else PLAYING
        self._resets: list[Done] = []   # reset requests not yet done
        self._step: _Step | None = None
        self._quit = False
        self._on_change = on_change
        self._answers: list[tuple[Done, tuple]] = []  # made under the lock, sent after it
        on_change(self._state)

    @property
    def state(self) -> int:
        """The current state (PLAYING, PAUSED, ...)."""
        return self._state

    @property
    def interrupted(self) -> bool:
        """A reset or quit is asked for: a wait of the loop within a sample (for its
        command) gives way, and the loop's next take() does it."""
        return bool(self._resets) or self._quit

    def _set(self, state: int) -> None:
        if state != self._state:
            self._state = state
            self._on_change(state)
            if state in (PLAYING, QUITTING) and self._step is not None:
                now = "ended" if state == QUITTING else NAMES[state]
                self._end_step(FAILED, f"the simulation {now} after {self._step.count} steps")
        self._cv.notify_all()

    def _answer(self, done: Done, *outcome) -> None:
        self._answers.append((done, outcome))

    def _send(self) -> None:
        """The answers made under the lock, sent (called after releasing it)."""
        if not self._answers:  # the loop's case, every sample: no lock taken
            return
        with self._cv:
            answers, self._answers = self._answers, []
        for done, outcome in answers:
            done(outcome)

    def _end_step(self, code: str, message: str) -> None:
        step, self._step = self._step, None
        self._answer(step.done, code, message, step.count)

    # ------------------------------------------------------------- requests (any thread)

    def set_state(self, target: int, done: Done) -> None:
        """SetSimulationState: PLAYING, PAUSED, STOPPED (pause + reset) or QUITTING."""
        with self._cv:
            now = self._state
            if now == QUITTING:
                self._answer(done, INCORRECT, "the simulation is ending")
            elif target == now:
                self._answer(done, ALREADY, f"already {NAMES[now]}")
            elif target in (PLAYING, PAUSED):
                self._set(target)
                self._answer(done, OK, "")
            elif target == QUITTING:
                self._quit = True
                self._cv.notify_all()
                self._answer(done, OK, "")
            elif target == STOPPED:
                self._resets.append(done)
                self._set(STOPPED)
            else:
                self._answer(done, UNSUPPORTED,
                             f"state {target} is not one this simulator has (no worlds)")
        self._send()

    def reset(self, done: Done) -> None:
        """Back to the initial state at t = 0; playing or paused stays as it was."""
        with self._cv:
            if self._state == QUITTING:
                self._answer(done, INCORRECT, "the simulation is ending")
            else:
                self._resets.append(done)
                self._cv.notify_all()
        self._send()

    def step(self, steps: int, done: Done, progress: Callable[[int], None] | None = None,
             cancelled: Callable[[], bool] = lambda: False) -> None:
        """Advance `steps` samples while paused (one at a time: progress(done) after each, a
        cancel between two); done((code, message, steps done)). The state stays paused."""
        with self._cv:
            if self._state not in (PAUSED, STOPPED):
                self._answer(done, FAILED, "stepping needs a paused simulation; it is "
                             f"{NAMES[self._state]}", 0)
            elif self._step is not None:
                self._answer(done, FAILED, "another step request is running", 0)
            elif steps <= 0:
                self._answer(done, OK, "", 0)
            else:
                self._step = _Step(steps, done, progress, cancelled)
                self._cv.notify_all()
        self._send()

    # ----------------------------------------------------------------- the loop (main thread)

    def take(self, stopped: Callable[[], bool], idle: Callable[[], None] = lambda: None
             ) -> tuple[str | None, bool]:
        """What the loop does next: (RESET | ADVANCE, paced) or (None, _) to end. Blocks while
        paused with no step asked for, calling idle() every POLL s meanwhile (outside the
        lock); paced: the advance is playing (not a step)."""
        while True:
            with self._cv:
                todo = self._next(stopped)
                if todo is None:
                    self._cv.wait(POLL)
            self._send()
            if todo is not None:
                return todo
            idle()

    def _next(self, stopped: Callable[[], bool]) -> tuple[str | None, bool] | None:
        """take()'s answer now, or None to wait (lock held)."""
        if stopped() or self._quit:
            return None, False
        if self._resets:
            return RESET, False
        if self._state == PLAYING:
            return ADVANCE, True
        step = self._step
        if step is not None and step.cancelled():
            self._end_step(OK, f"cancelled after {step.count} steps")
        elif step is not None:
            step.granted = True
            self._set(PAUSED)  # a stopped simulation stepped is paused at t > 0
            return ADVANCE, False
        return None

    def advanced(self) -> None:
        """One sample done (a step granted is then done)."""
        progress = None
        with self._cv:
            step = self._step
            if step is not None and step.granted:
                step.granted, step.count = False, step.count + 1
                progress = step.progress
                if step.count == step.steps:
                    self._end_step(OK, "")
        if progress is not None:
            progress(step.count)
        self._send()

    def restarted(self) -> None:
        """The loop is back at t = 0: every reset asked for is done."""
        with self._cv:
            for done in self._resets:
                self._answer(done, OK, "")
            self._resets = []
            self._cv.notify_all()
        self._send()

    def end(self) -> None:
        """The loop has ended (duration, stop, quit or fault): what is pending fails, and so
        does every request from here on."""
        with self._cv:
            self._set(QUITTING)
            for done in self._resets:
                self._answer(done, FAILED, "the simulation ended before the reset was done")
            self._resets = []
        self._send()
