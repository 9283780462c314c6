"""The play / pause / step / reset state machine (nodes.sim_control), with a loop thread that
counts samples as the simulator's does: the requests' semantics without a ROS graph."""
import threading

import pytest

from rpr_flex_ros.nodes import sim_control as ctl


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
    code, _, done = paused.control.step(10)
    assert (code, done, paused.k) == (ctl.OK, 10, 10)  # exactly the steps asked for
    assert paused.control.state == ctl.PAUSED


def test_step_reports_each_sample_and_stops_on_cancel(paused):
    seen = []
    code, message, done = paused.control.step(1000, seen.append, lambda: len(seen) >= 3)
    assert (code, done, paused.k, seen) == (ctl.OK, 3, 3, [1, 2, 3])
    assert "cancelled after 3 steps" in message


def test_step_while_playing_fails_and_changes_nothing():
    loop = Loop(paused=False, last_k=None)
    try:
        code, message, done = loop.control.step(5)
        assert (code, done) == (ctl.FAILED, 0) and "paused" in message
    finally:
        loop.close()


def test_stopped_is_paused_and_reset(paused):
    paused.control.step(7)
    assert paused.control.set_state(ctl.STOPPED) == (ctl.OK, "")
    assert (paused.k, paused.resets, paused.control.state) == (0, 1, ctl.STOPPED)
    assert paused.control.set_state(ctl.STOPPED)[0] == ctl.ALREADY
    paused.control.step(2)  # a stopped simulation can be stepped: paused at t > 0 then
    assert (paused.k, paused.control.state) == (2, ctl.PAUSED)


def test_reset_returns_once_the_loop_is_back_at_zero_and_keeps_the_state(paused):
    paused.control.step(4)
    assert paused.control.reset()[0] == ctl.OK
    assert (paused.k, paused.resets, paused.control.state) == (0, 1, ctl.PAUSED)


def test_quitting_ends_the_loop_and_later_requests_fail(paused):
    assert paused.control.set_state(ctl.QUITTING)[0] == ctl.OK
    paused.thread.join(timeout=5)
    assert not paused.thread.is_alive() and paused.control.state == ctl.QUITTING
    assert paused.control.step(1)[0] == ctl.FAILED
    assert paused.control.reset()[0] == ctl.INCORRECT
    assert paused.states == [ctl.PAUSED, ctl.QUITTING]  # every change published once


def test_a_step_past_the_end_of_the_run_fails_with_what_was_done():
    loop = Loop(paused=True, last_k=3)
    try:
        code, message, done = loop.control.step(10)
        assert (code, done) == (ctl.FAILED, 3) and "ended" in message
    finally:
        loop.close()
