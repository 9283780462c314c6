"""Live trajectory changes (model.trajectory.Plan): C2 blends with an integrated phase."""
import math

import numpy as np
import pytest

from rpr_flex_ros.errors import WorkspaceError
from rpr_flex_ros.model import params
from rpr_flex_ros.model.trajectory import Plan, driving, reference, smoothstep

H = 1e-5  # s, finite-difference step


@pytest.fixture(scope="module")
def m():
    return params.load("3rpr")


def test_an_unchanged_plan_is_eq22_bit_for_bit(m):
    t = np.arange(200) / 1000.0
    assert np.array_equal(np.array(Plan(m).driving(t)), np.array(driving(m, t)))


def test_smoothstep_derivatives_and_integral_match_finite_differences():
    tau = np.linspace(0.05, 0.95, 19)
    s, ds, dds, integral = smoothstep(tau)
    h = 1e-5
    fd = lambda k: (smoothstep(tau + h)[k] - smoothstep(tau - h)[k]) / (2 * h)
    # central differences of a degree-6 polynomial: error h^2/6 max|f'''| < 1e-8 here
    assert np.allclose(fd(0), ds, atol=1e-8) and np.allclose(fd(1), dds, atol=1e-7)
    assert np.allclose(fd(3), s, atol=1e-8)
    assert smoothstep(1.0)[3] == pytest.approx(0.5)


def _blended(m):
    """3-RPR: radius 30 -> 25 mm, 10 -> 12 Hz, centre and phi_p moved, over 40 ms from 50 ms."""
    return Plan(m).changed(0.05, 0.04, radius=0.025, frequency=12.0,
                           centre=(-0.028, 0.002), orientation=math.pi / 4 + 0.05)


def test_the_blend_is_c2_at_both_joints(m):
    plan = _blended(m)
    change = plan.changes[-1]
    eps = 1e-9  # s either side of a joint
    inner = np.linspace(0.0, 0.2, 4001)
    rows = plan.rows(inner)
    # bound of each derivative's own rate: |d/dt q| over the path (vel for pos, acc for vel,
    # and the jerk, by differences of acc, for acc); a jump at a joint would exceed 2 eps bound
    jerk = np.abs(np.diff(rows[:, 2], axis=0) / np.diff(inner)[:, None]).max(0)
    bound = [np.abs(rows[:, 1]).max(0), np.abs(rows[:, 2]).max(0), jerk]
    for joint in (change.start, change.start + change.blend_time):
        before, after = plan.rows([joint - eps])[0], plan.rows([joint + eps])[0]
        for d in range(3):
            assert np.all(np.abs(after[d] - before[d]) <= 2 * eps * bound[d] * 1.01 + 1e-15), \
                (joint, d, after[d] - before[d])
    # and the instant switch the blend replaces would jump by the full change (5 mm)
    assert np.abs(Plan(m).rows([0.05])[0, 0] - _instant(m).rows([0.05])[0, 0]).max() > 1e-3


def _instant(m):
    return Plan(params.load("3rpr", {"trajectory.radius": 0.025, "trajectory.frequency": 12.0,
                                     "trajectory.centre": [-0.028, 0.002]}))


def test_velocity_and_acceleration_are_the_derivatives_across_the_blend(m):
    plan = _blended(m)
    t = np.linspace(0.045, 0.1, 56)  # before, in and after the blend
    rows, plus, minus = plan.rows(t), plan.rows(t + H), plan.rows(t - H)
    # central differences: error <= h^2/6 |q'''|; the third derivative of pos (jerk), of vel
    # (snap) bounded from differences of acc with a factor 10 of room
    jerk = np.abs((plus[:, 2] - minus[:, 2]) / (2 * H)).max()
    snap = np.abs((plus[:, 2] - 2 * rows[:, 2] + minus[:, 2]) / H ** 2).max()
    assert np.abs((plus[:, 0] - minus[:, 0]) / (2 * H) - rows[:, 1]).max() <= 10 * H ** 2 / 6 * jerk
    assert np.abs((plus[:, 1] - minus[:, 1]) / (2 * H) - rows[:, 2]).max() <= 10 * H ** 2 / 6 * snap + 1e-9


def test_the_phase_is_integrated_so_the_new_circle_runs_at_its_frequency(m):
    plan = _blended(m)
    end = plan.settled
    t = end + np.linspace(0.0, 1.0 / 12.0, 5)
    pos = plan.reference(t).pos
    c = np.array([-0.028, 0.002])
    r = np.linalg.norm(pos[:, :2] - c, axis=1)
    angle = np.unwrap(np.arctan2(pos[:, 1] - c[1], pos[:, 0] - c[0]))
    assert np.allclose(r, 0.025, atol=1e-12)
    assert np.allclose(np.diff(angle), 2 * math.pi * 12.0 * (1 / 12.0 / 4), atol=1e-9)
    assert plan.reference(end).pos[2] == pytest.approx(math.pi / 4 + 0.05, abs=1e-15)


def test_the_plan_before_the_change_is_the_old_one(m):
    t = np.arange(50) / 1000.0  # up to 49 ms; the change starts at 50 ms
    assert np.array_equal(_blended(m).rows(t), Plan(m).rows(t))
    assert np.array_equal(_blended(m).reference(t).pos, reference(m, t).pos)


def test_a_change_during_a_blend_waits_for_it_to_end(m):
    plan = _blended(m).changed(0.06, 0.02, radius=0.02)
    assert plan.changes[-1].start == pytest.approx(0.09)


def test_an_unreachable_change_is_refused_by_the_check(m):
    with pytest.raises(WorkspaceError, match="chain"):
        Plan(m).changed(0.05, 0.04, radius=0.3).check_reachable()
    _blended(m).check_reachable()  # the moderate change passes
