"""Controllers: the rigid feedforward against the prescribed rigid run, the references, and
the vibration-aware law against the baseline at equal peak effort."""
import numpy as np
import pytest

from rpr_flex_ros.control import reference as ref
from rpr_flex_ros.control.command import effort_vector
from rpr_flex_ros.control.laws import Pd, Tip
from rpr_flex_ros.control.loading import configured
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.control.plugin import Sensors, gains_of
from rpr_flex_ros.errors import ControllerError, ParameterError
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.model.kinematics import rigid_ik
from rpr_flex_ros.model.trajectory import Plan, reference


@pytest.mark.parametrize("name", ["1rpr", "2rpr", "3rpr"])
def test_feedforward_is_the_prescribed_rigid_runs_multipliers(name):
    # Two routes to the rigid inverse dynamics of [rho_d, theta_d, phi_p]: the linear solve
    # of control.reference and the driving multipliers of a prescribed run of the rigid
    # model (DAE, rtol 1e-10). They agree to the run's tolerance.
    m = params.load(name, {"model.modes": 0, "solver.rtol": 1e-10, "solver.atol": 1e-12})
    run = solver.simulate(m, 0.05, 1000.0)
    u = ref.feedforward(m, run.t)
    scale = np.abs(run.actuator).max(0)
    np.testing.assert_allclose(u / scale, run.actuator / scale, rtol=0, atol=1e-7)


def test_joint_reference_is_the_rigid_ik_of_the_reference():
    m = params.load("3rpr_prismatic")
    t = np.linspace(0.0, 0.1, 11)
    pos, vel, _ = ref.joint_reference(m, t)
    rho, _ = rigid_ik(m, reference(m, t).pos)
    np.testing.assert_allclose(pos, rho, rtol=0, atol=1e-15)
    # rates against a central difference of the positions (O(h^2) = 1e-9 m/s here)
    h = 1e-6
    diff = (ref.joint_reference(m, t + h)[0] - ref.joint_reference(m, t - h)[0]) / (2 * h)
    np.testing.assert_allclose(vel, diff, rtol=0, atol=1e-6)


def test_gains_are_validated_with_units():
    assert gains_of(Pd, {"kp_rho": 1e3}).kp_rho == 1e3
    with pytest.raises(ParameterError, match=r"gains.kd_theta = -1.0 N m s/rad is out of range"):
        gains_of(Tip, {"kd_theta": -1.0})
    with pytest.raises(ParameterError, match="unknown key 'gains.kp'"):
        gains_of(Pd, {"kp": 1.0})
    with pytest.raises(ParameterError, match="unknown key 'gains.alpha'"):  # law tip's only
        gains_of(Pd, {"alpha": 0.5})
    with pytest.raises(ControllerError, match="controller 'lqr' is not installed"):
        configured(params.load("1rpr"), "lqr", rate=1000.0)


@pytest.mark.parametrize("name", ["1rpr", "3rpr"])
def test_tip_feedback_beats_pd_at_equal_peak_effort(name):
    # Law (b) against law (a) on the paper's circle, 0.1 s at 1 kHz. (a) runs unlimited; (b)
    # gets (a)'s peak efforts as its saturation limits, so it can never use more. It must
    # cut the RMS platform deviation by at least 20 % (observed: 63 % 1-RPR, 61 % 3-RPR).
    m = params.load(name, {"actuation.mode": "effort"})
    base = closed_loop(m, "pd", 0.1, 1000.0)
    peak = np.abs(base.effort).max(0)
    capped = params.load(name, {"actuation.mode": "effort", "actuation.limits": peak.tolist()})
    tip = closed_loop(capped, "tip", 0.1, 1000.0)
    assert np.all(np.abs(tip.effort).max(0) <= peak)
    rms = lambda r: float(np.sqrt(np.mean(r.deviation ** 2)))
    assert rms(tip) <= 0.8 * rms(base), (rms(tip), rms(base))


def _states(m, count):
    """count states of a short PD closed loop at 1 kHz: measurements off the reference."""
    run = closed_loop(m, "pd", count / 1000.0, 1000.0)
    return [Sensors(m)(np.concatenate([x, xd])) for x, xd in zip(run.x, run.xd)]


def per_sample(m, law, plan=None):
    """The plugin with a Table of no rate: every sample's terms computed alone."""
    plugin = configured(m, law, rate=1000.0, plan=plan)
    plugin.table = ref.Table(m, None, platform=plugin.platform, plan=plan)
    return plugin.update


@pytest.mark.parametrize("name, law", [("3rpr", "pd"), ("3rpr", "tip"),
                                       ("3rpr_prismatic", "tip")])
def test_blocks_of_reference_terms_give_the_per_sample_numbers(name, law):
    # The lockstep node and the studies call the law with rate (terms a block of samples at
    # a time, vectorised); a law without rate computes each sample alone. Same operations
    # per row, so the efforts agree bit for bit, across a block boundary too (the lockstep
    # run is checked against the offline loop at that level).
    m = params.load(name, {"actuation.mode": "effort"})
    meas = _states(m, 4)[-1]
    blocked, single = configured(m, law, rate=1000.0).update, per_sample(m, law)
    for k in [0, 1, ref.BLOCK - 1, ref.BLOCK, ref.BLOCK + 1, 3]:
        t = k / 1000.0
        np.testing.assert_array_equal(blocked(t, meas), single(t, meas))
    off_grid = 0.0015  # not a sample time: computed alone, like the law without rate
    np.testing.assert_array_equal(blocked(off_grid, meas), single(off_grid, meas))


@pytest.mark.parametrize("law", ["pd", "tip"])
def test_a_new_plan_drops_the_terms_of_the_old_one(law):
    # A live change (a new Plan) assigned to a law that has already computed a block along
    # the old reference: from the change on it tracks the new plan exactly as a law built on
    # it, before it the two plans agree (Plan keeps the past), and the new terms differ from
    # the stale ones by the change itself (2 mm of radius: far above rounding).
    m = params.load("3rpr", {"actuation.mode": "effort"})
    meas = _states(m, 4)[-1]
    plugin = configured(m, law, rate=1000.0)
    ctrl = plugin.update
    t_late, t_early = 0.06, 0.005
    stale = ctrl(t_late, meas)
    plan = Plan(m).changed(0.01, 0.04, radius=m.trajectory.radius + 2e-3)
    plugin.follow(plan)
    fresh = configured(m, law, rate=1000.0, plan=plan).update
    np.testing.assert_array_equal(ctrl(t_late, meas), fresh(t_late, meas))
    np.testing.assert_array_equal(ctrl(t_early, meas), per_sample(m, law)(t_early, meas))
    assert np.abs(ctrl(t_late, meas) - stale).max() > 1e-3


@pytest.mark.parametrize("names, values, message", [
    (["theta_1", "rho_1", "phi_p"], [1.0, 2.0, float("nan")], "phi_p = nan must be finite"),
    (["rho_1", "theta_1", "rho_2"], [1.0, 2.0, 3.0], "joint 'rho_2' is not actuated"),
    (["rho_1", "theta_1", "rho_1"], [1.0, 2.0, 3.0], "joint 'rho_1' is named twice"),
    (["rho_1", "theta_1", "psi"], [1.0, 2.0, 3.0], "unknown joint 'psi'"),
    (["rho_1", "theta_1"], [1.0, 2.0], "no effort for phi_p"),
    (["rho_1", "theta_1", "phi_p"], [1.0, 2.0], "3 names but 2 efforts"),
])
def test_bad_effort_commands_are_one_clear_line(names, values, message):
    m = params.load("3rpr", {"actuation.mode": "effort"})
    with pytest.raises(ParameterError, match=message):
        effort_vector(m, names, values)


def test_effort_commands_are_taken_by_name_in_any_order():
    m = params.load("3rpr", {"actuation.mode": "effort"})
    u = effort_vector(m, ["phi_p", "rho_1", "theta_1"], [3.0, 1.0, 2.0])
    np.testing.assert_array_equal(u, [1.0, 2.0, 3.0])
