"""The wall-clock pacing of the simulator's loop (nodes.pacing), without ROS: a live change
of real_time_factor acts at once, also on the sample already waiting (issue 17: at 1e-6 a
sample was due 1000 s later, and setting 1.0 afterwards changed nothing)."""
from __future__ import annotations

import threading
import time

import pytest

from rpr_flex_ros.nodes.pacing import Pacer
from rpr_flex_ros.nodes.stop import POLL

RATE = 1000.0  # Hz


class Flag:
    requested = False


def waiting(pacer: Pacer, k: int, stop: Flag) -> threading.Thread:
    thread = threading.Thread(target=pacer.wait, args=(k, stop), daemon=True)
    thread.start()
    return thread


@pytest.mark.parametrize("tiny", [1e-6, 1e-300])
def test_a_factor_set_while_a_sample_waits_acts_at_once(tiny):
    pacer, stop = Pacer(RATE, tiny), Flag()
    pacer.start(0)
    thread = waiting(pacer, 1, stop)  # due 1 ms / tiny from now: 1000 s, or 1e297 s
    time.sleep(0.3)
    assert thread.is_alive()  # paced at tiny: still waiting
    changed = time.monotonic()
    pacer.rtf = 1.0
    thread.join(timeout=10 * POLL)
    waited = time.monotonic() - changed
    stop.requested = True  # ends a wait that did not see the change (the test fails)
    assert not thread.is_alive() and waited < 10 * POLL


def test_paced_samples_are_never_early_and_unpaced_ones_never_wait():
    pacer, stop = Pacer(RATE, 0.5), Flag()  # 2 ms of wall time per sample
    pacer.start(0)
    begin = time.monotonic()
    for k in range(1, 51):
        pacer.wait(k, stop)
    assert time.monotonic() - begin >= 50 * 2e-3
    pacer.rtf = 0.0
    begin = time.monotonic()
    for k in range(51, 1051):
        pacer.wait(k, stop)
    assert time.monotonic() - begin < 1.0  # no sleep: 1000 samples at once
