"""The play / pause / step / reset state machine (nodes.sim_control), with a loop thread that
counts samples as the simulator's does: the requests' semantics without a ROS graph. A
request never blocks its caller: it is answered through its done callback, by the loop."""
import threading

import pytest

from rpr_flex_ros.nodes import sim_control as ctl

ANSWER_TIMEOUT = 5.0  # s for the loop thread to answer a request


class Answer:
    """A request's done callback; outcome() waits for it (it is called exactly once)."""

    def __init__(self) -> None:
        self.outcomes = []
        self._event = threading.Event()

    def __call__(self, outcome) -> None:
        self.outcomes.append(outcome)
        self._event.set()

    def outcome(self):
        assert self._event.wait(ANSWER_TIMEOUT), "no answer"
        assert len(self.outcomes) == 1, self.outcomes
        return self.outcomes[0]


def call(method, *args, **kwargs):
    """method(*args, done, **kwargs), returning the outcome once answered."""
    answer = Answer()
    method(*args, answer, **kwargs)
    return answer.outcome()


class Loop:
    """Stands for the simulation loop: k counts samples, a reset sets it back to 0."""

    def __init__(self, paused: bool, last_k: int | None = None) -> None:
        self.states = []
        self.control = ctl.Control(paused, self.states.append)
        self.k, self.last_k, self.resets = 0, last_k, 0
        self.stop = False
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self) -> None:
        try:
            while self.last_k is None or self.k < self.last_k:
                todo, _ = self.control.take(lambda: self.stop)
                if todo is None:
                    return
                if todo == ctl.RESET:
                    self.k, self.resets = 0, self.resets + 1
                    self.control.restarted()
                    continue
                self.k += 1
                self.control.advanced()
        finally:
            self.control.end()

    def close(self) -> None:
        self.stop = True
        self.thread.join(timeout=5)


@pytest.fixture
def paused():
    loop = Loop(paused=True)
    yield loop
    loop.close()


def test_started_paused_nothing_advances_until_stepped(paused):
    assert paused.control.state == ctl.PAUSED and paused.k == 0
    code, _, done = call(paused.control.step, 10)
    assert (code, done, paused.k) == (ctl.OK, 10, 10)  # exactly the steps asked for
    assert paused.control.state == ctl.PAUSED


def test_step_reports_each_sample_and_stops_on_cancel(paused):
    seen = []
    code, message, done = call(paused.control.step, 1000, progress=seen.append,
                               cancelled=lambda: len(seen) >= 3)
    assert (code, done, paused.k, seen) == (ctl.OK, 3, 3, [1, 2, 3])
    assert "cancelled after 3 steps" in message


def test_step_while_playing_fails_and_changes_nothing():
    loop = Loop(paused=False, last_k=None)
    try:
        code, message, done = call(loop.control.step, 5)
        assert (code, done) == (ctl.FAILED, 0) and "paused" in message
    finally:
        loop.close()


def test_stopped_is_paused_and_reset(paused):
    call(paused.control.step, 7)
    assert call(paused.control.set_state, ctl.STOPPED) == (ctl.OK, "")
    assert (paused.k, paused.resets, paused.control.state) == (0, 1, ctl.STOPPED)
    assert call(paused.control.set_state, ctl.STOPPED)[0] == ctl.ALREADY
    call(paused.control.step, 2)  # a stopped simulation can be stepped: paused at t > 0
    assert (paused.k, paused.control.state) == (2, ctl.PAUSED)


def test_reset_returns_once_the_loop_is_back_at_zero_and_keeps_the_state(paused):
    call(paused.control.step, 4)
    assert call(paused.control.reset)[0] == ctl.OK
    assert (paused.k, paused.resets, paused.control.state) == (0, 1, ctl.PAUSED)


def test_quitting_ends_the_loop_and_later_requests_fail(paused):
    assert call(paused.control.set_state, ctl.QUITTING)[0] == ctl.OK
    paused.thread.join(timeout=5)
    assert not paused.thread.is_alive() and paused.control.state == ctl.QUITTING
    assert call(paused.control.step, 1)[0] == ctl.FAILED
    assert call(paused.control.reset)[0] == ctl.INCORRECT
    assert paused.states == [ctl.PAUSED, ctl.QUITTING]  # every change published once


def test_a_step_past_the_end_of_the_run_fails_with_what_was_done():
    loop = Loop(paused=True, last_k=3)
    try:
        code, message, done = call(loop.control.step, 10)
        assert (code, done) == (ctl.FAILED, 3) and "ended" in message
    finally:
        loop.close()


def test_requests_before_the_loop_runs_hold_no_thread_and_are_all_answered():
    # issue 17: eight reset calls before t = 0 each held one of the eight executor threads.
    # Here no loop runs yet: a thousand requests return at once, unanswered, and the first
    # take() of the loop answers every reset (one restart does them all).
    control = ctl.Control(False, lambda state: None)
    answers = [Answer() for _ in range(1000)]
    for answer in answers:
        control.reset(answer)
    assert not any(a.outcomes for a in answers) and control.interrupted
    assert control.take(lambda: False) == (ctl.RESET, False)
    control.restarted()
    assert all(a.outcome() == (ctl.OK, "") for a in answers)
    assert not control.interrupted and control.take(lambda: False) == (ctl.ADVANCE, True)


def test_a_pause_or_play_while_stepping_is_answered_at_once(paused):
    # a step of a million samples is running; playing is answered at once and ends the step
    # with what it had done (before, every request waited for its own executor thread)
    step = Answer()
    paused.control.step(1_000_000, step)
    assert call(paused.control.set_state, ctl.PLAYING) == (ctl.OK, "")
    code, message, done = step.outcome()
    assert code == ctl.FAILED and "playing after" in message and 0 <= done < 1_000_000
    assert call(paused.control.set_state, ctl.PAUSED) == (ctl.OK, "")
    assert paused.control.state == ctl.PAUSED


def test_a_second_step_while_one_runs_is_refused_at_once(paused):
    first = Answer()
    paused.control.step(1_000_000, first)
    code, message, done = call(paused.control.step, 1)
    assert (code, done) == (ctl.FAILED, 0) and "another step" in message
    call(paused.control.set_state, ctl.QUITTING)
    assert first.outcome()[0] == ctl.FAILED
