"""Stop-and-hold reference (trajectory.stop_time): C2 at both ends of the deceleration, at
rest afterwards, checked for reachability, and the same numbers wherever the reference is
used (offline drive, the trajectory node's Plan, the controller's joint references)."""
import math

import numpy as np
import pytest

from rpr_flex_ros.control.reference import joint_reference
from rpr_flex_ros.errors import ParameterError, WorkspaceError
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import Simulation, simulate
from rpr_flex_ros.model.trajectory import Plan, check_trajectory, driving, reference

STOP, SPAN = 0.1, 0.05  # s


@pytest.fixture(scope="module")
def m():
    return params.load("3rpr", {"trajectory.stop_time": STOP, "trajectory.stop_duration": SPAN})


def test_default_is_never_and_bounds_come_from_the_metadata():
    tr = params.load("1rpr").trajectory
    assert tr.stop_time is None and tr.stop_duration == 0.05
    with pytest.raises(ParameterError, match="stop_time"):
        params.load("1rpr", {"trajectory.stop_time": -0.1})
    with pytest.raises(ParameterError, match="stop_duration"):
        params.load("1rpr", {"trajectory.stop_duration": 0.0})


def test_before_the_stop_the_reference_is_eq22_bit_for_bit(m):
    t = np.arange(100) / 1000.0  # < STOP
    plain = params.load("3rpr")
    assert np.array_equal(np.array(driving(m, t)), np.array(driving(plain, t)))


def test_pos_vel_acc_are_continuous_at_both_ends_of_the_deceleration(m):
    eps = 1e-9  # s either side of a joint
    t = np.linspace(0.0, 0.3, 30001)
    rows = Plan(m).rows(t)
    # a continuous quantity moves at most 2 eps * (its rate's bound) across a joint: vel for
    # pos, acc for vel, the jerk (differences of acc) for acc; a jump would be orders larger
    jerk = np.abs(np.diff(rows[:, 2], axis=0) / np.diff(t)[:, None]).max(0)
    bound = [np.abs(rows[:, 1]).max(0), np.abs(rows[:, 2]).max(0), jerk]
    for joint in (STOP, STOP + SPAN):
        before, after = Plan(m).rows([joint - eps])[0], Plan(m).rows([joint + eps])[0]
        for d in range(3):
            assert np.all(np.abs(after[d] - before[d]) <= 2 * eps * bound[d] * 1.01 + 1e-15), \
                (joint, d, after[d] - before[d])
    # the speed before the stop is the circle's R * 2 pi f (a jump to rest would be all of it)
    assert np.linalg.norm(Plan(m).rows([STOP - eps])[0, 1, :2]) == pytest.approx(
        0.03 * 2 * math.pi * 10.0, rel=1e-6)


def test_at_rest_after_the_stop_on_the_circle_where_the_phase_ended(m):
    t = np.linspace(STOP + SPAN, 1.0, 500)
    ref = reference(m, t)
    assert np.all(ref.vel == 0.0) and np.all(ref.acc == 0.0)
    assert np.all(ref.pos == ref.pos[0])
    # phase: 2 pi f STOP + 2 pi f SPAN / 2 (the integral of the falling smoothstep rate)
    theta = 2 * math.pi * 10.0 * (STOP + SPAN / 2)
    centre = np.array([-0.03, 0.0])
    assert np.allclose(ref.pos[0, :2], centre + 0.03 * np.array([math.cos(theta),
                                                                  math.sin(theta)]), atol=1e-15)


def test_reachability_is_checked_with_a_stop(m):
    """The stop stays on the circle, so the check (first revolution, then the stopping
    interval and the held pose) passes where the circle fits and refuses where it does not."""
    check_trajectory(m, 0.3)
    bad = params.load("3rpr", {"trajectory.radius": 0.3, "trajectory.stop_time": 0.01})
    with pytest.raises(WorkspaceError, match="leaves the workspace"):
        check_trajectory(bad, 0.2)


def test_stepping_api_and_batch_follow_the_stop_identically(m):
    """Prescribed mode: the kernel's built-in drive knows no stop, so the stepping API
    passes the Python drive; batch and stepped runs stay bit-identical."""
    rate, duration = 1000.0, 0.2
    batch = simulate(m, duration, rate=rate)
    sim = Simulation(m)
    rows = [sim.advance(k / rate) for k in range(1, round(duration * rate) + 1)]
    x = np.concatenate([r.x for r in rows])
    assert np.array_equal(x, batch.x[1:])
    # the platform comes to rest with the reference (drive) held
    assert np.all(batch.drive[batch.t >= STOP + SPAN] == batch.drive[-1])


def test_controller_references_follow_the_stop(m):
    t = np.linspace(STOP + SPAN, 0.3, 20)
    pos, vel, acc = joint_reference(m.replace(actuation=params.Actuation(mode="effort")), t)
    assert np.all(vel == 0.0) and np.all(acc == 0.0) and np.all(pos == pos[0])


def test_live_changes_are_refused_on_a_stopping_reference(m):
    with pytest.raises(ValueError, match="stop_time"):
        Plan(m).changed(0.2, 0.05, radius=0.02)
