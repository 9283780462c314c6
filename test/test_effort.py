"""Effort actuation: the effort-mode DAE against the prescribed run it must retrace, an
independent scipy implementation of the closed loop, energy and work, and bad input."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from rpr_flex_ros.control.loading import configured
from rpr_flex_ros.control.plugin import Sensors
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.errors import ParameterError
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.model.dynamics import Packed, constraints, gamma, mass_and_forces

TIGHT = {"solver.rtol": 1e-11, "solver.atol": 1e-12}


def effort_model(name, **extra):
    return params.load(name, {**TIGHT, "actuation.mode": "effort", **extra})


@pytest.mark.parametrize("name", ["1rpr", "2rpr", "3rpr"])
def test_prescribed_efforts_retrace_the_prescribed_run(name):
    # The prescribed run's driving multipliers are the generalised forces on rho_d, theta_d,
    # phi_p that move the robot along its path; applied as efforts (closure constraints only)
    # they must retrace that path. Sampled at 10 kHz and interpolated C2 (spline values,
    # rates and curvatures into the kernel's quintic per interval); the required 1e-6 m over
    # 0.1 s is 25x the observed 4e-8 m (2-RPR; 1e-8 m at 20 kHz: the interpolation error).
    rate, duration = 10_000.0, 0.1
    pres = solver.simulate(params.load(name, TIGHT), duration, rate)
    u = CubicSpline(pres.t, pres.actuator)
    m = effort_model(name)
    sim = solver.Simulation(m)
    res = sim.run_efforts(pres.t, u(pres.t), u(pres.t, 1), u(pres.t, 2))
    gap = np.hypot(*(res.pose[:, :2] - pres.pose[:, :2]).T)
    assert gap.max() < 1e-6, f"{name}: effort run leaves the prescribed path by {gap.max():.3g} m"
    # phi_p: the platform's inertia is 6x smaller than a cylinder's, so the same relative
    # interpolation error of its torque turns it more (observed 2e-6 rad on the 2-RPR)
    assert np.abs(res.pose[:, 2] - pres.pose[:, 2]).max() < 1e-5  # rad


def independent_loop(m, law, duration, rate):
    """The closed loop again, on the DAE with scipy: M, Q, closure Phi_q and gamma from the
    model (their own tests check them against Lagrange's equations), the effort added to Q
    by hand at the actuated coordinates, KKT solved by numpy, scipy's DOP853 per control
    interval, no projection, saturation by np.clip."""
    p = Packed(m, "prescribed")  # closure rows come first
    idx = list(m.actuated_coordinates)
    limits = np.array(m.actuation.limits) if m.actuation.limits else np.full(len(idx), np.inf)
    nc = 2 * m.n
    y = solver.Simulation(m).y.copy()
    N = len(y) // 2
    mass, force = np.empty((N, N)), np.empty(N)
    phi, jac, gam = np.empty(nc + 3), np.empty((nc + 3, N)), np.empty(nc + 3)
    drv = np.zeros((3, 3))

    def rhs(t, z, u):
        q, qd = z[:N], z[N:]
        mass_and_forces(p, q, qd, t, mass, force)
        force[idx] += u
        constraints(p, q, drv, phi, jac)
        gamma(p, q, qd, drv, gam)
        kkt = np.block([[mass, jac[:nc].T], [jac[:nc], np.zeros((nc, nc))]])
        sol = np.linalg.solve(kkt, np.concatenate([force, gam[:nc]]))
        return np.concatenate([qd, sol[:N]])

    t = np.arange(int(round(duration * rate)) + 1) / rate
    plugin = configured(m, law, rate=rate)
    sensors = Sensors(m, plugin.reads)
    poses = [y[2 * m.n:2 * m.n + 3].copy()]
    for k in range(len(t) - 1):
        u = np.clip(plugin.update(t[k], sensors(y)), -limits, limits)
        out = solve_ivp(rhs, (t[k], t[k + 1]), y, method="DOP853", rtol=1e-12, atol=1e-14,
                        args=(u,))
        y = out.y[:, -1]
        poses.append(y[2 * m.n:2 * m.n + 3].copy())
    return t, np.array(poses)


@pytest.mark.parametrize("name, law", [("1rpr", "pd"), ("2rpr", "tip"), ("3rpr_prismatic", "tip")])
def test_closed_loop_matches_an_independent_implementation(name, law):
    # Same law, same ZOH at 1 kHz over 50 samples; the kernel at rtol 1e-11 against scipy at
    # 1e-12: the platform poses must agree to 1e-8 m (observed 2e-14 m). One mode per link:
    # the Python twin costs ~1 s per control interval at r = 3 (the 3 kHz third mode), and
    # the r = 3 effort DAE is checked by the retrace and energy tests.
    m = effort_model(name, **{"model.modes": 1})
    res = closed_loop(m, law, 0.05, 1000.0)
    t, poses = independent_loop(m, law, 0.05, 1000.0)
    np.testing.assert_array_equal(res.t, t)
    gap = np.abs(res.pose - poses).max()
    assert gap < 1e-8, f"{name}/{law}: kernel loop and scipy loop differ by {gap:.3g}"


def rest_with_modal_displacement(m):
    pos = solver.driving(m, 0.0)[0]
    eta0 = np.zeros((m.n, m.r))
    eta0[:, 0] = 1e-4  # m: a first-mode tip deflection of about 0.2 mm on every link
    return solver.Simulation(m, eta0=eta0, drive0=(pos, np.zeros(3), np.zeros(3)))


@pytest.mark.parametrize("name", ["1rpr", "3rpr_prismatic"])
def test_energy_is_conserved_without_effort(name):
    # Effort mode keeps only the closure constraints, which do no work: with no damping, no
    # load and zero effort the energy T + V must stay put (1e-8 relative over 1 s; observed
    # 2e-10 at rtol 1e-12, the projection onto the closure manifold being the only loss).
    m = effort_model(name, **{"solver.rtol": 1e-12, "solver.atol": 1e-13})
    sim = rest_with_modal_displacement(m)
    e0 = sim.energy()
    t = solver.time_grid(1.0, 100.0)
    zero = np.zeros((len(t), len(m.actuated)))
    res = sim.run_efforts(t, zero, zero, zero)
    drift = np.abs(res.energy() - e0).max() / e0
    assert drift < 1e-8, f"{name}: energy drift {drift:.3g} of {e0:.4g} J"


@pytest.mark.parametrize("name", ["1rpr", "3rpr_prismatic"])
def test_energy_change_equals_the_work_of_held_efforts(name):
    # Under a zero-order hold each effort is constant over its interval, so the work it does
    # is exactly u_k . (q(t_k+1) - q(t_k)) on the actuated coordinates (required 1e-6
    # relative, observed 1e-10).
    m = effort_model(name, **{"solver.rtol": 1e-12, "solver.atol": 1e-13})
    sim = rest_with_modal_displacement(m)
    idx = list(m.actuated_coordinates)
    rng = np.random.default_rng(7)
    scale = np.array([0.5 if j.startswith("rho") else 0.02 for j in m.actuated])
    e = [sim.energy()]
    work = 0.0
    for k in range(1, 101):  # 0.1 s at 1 kHz
        u = scale * rng.uniform(-1.0, 1.0, len(idx))
        before = sim.y[idx].copy()
        sim.advance(k / 1000.0, effort=u)
        work += u @ (sim.y[idx] - before)
        e.append(sim.energy())
    change = e[-1] - e[0]
    assert abs(change - work) < 1e-6 * max(abs(work), max(e)), (change, work)


def test_bad_efforts_are_refused_before_integration():
    m = effort_model("1rpr")
    sim = solver.Simulation(m)
    y0 = sim.y.copy()
    for bad in (np.array([math.nan, 0.0, 0.0]), np.array([0.0, math.inf, 0.0])):
        with pytest.raises(ParameterError, match="must be finite"):
            sim.advance(0.001, effort=bad)
        np.testing.assert_array_equal(sim.y, y0)
        assert sim.t == 0.0
    with pytest.raises(ParameterError, match="expected 3 efforts"):
        sim.advance(0.001, effort=np.zeros(2))


@pytest.mark.parametrize("joints, message", [
    (["rho_1", "rho_9"], "unknown joint 'rho_9'"),
    (["rho_1", "rho_1"], "named twice"),
    (["eta_1"], "unknown joint 'eta_1'"),
])
def test_bad_joint_names_are_one_clear_line(joints, message):
    with pytest.raises(ParameterError, match=message):
        params.load("3rpr", {"actuation.joints": joints})


def test_saturation_reports_the_applied_effort():
    m = effort_model("1rpr", **{"actuation.limits": [1.0, 0.1, 0.01]})
    sim = solver.Simulation(m)
    row = sim.advance(0.001, effort=np.array([5.0, -0.05, -3.0]))
    np.testing.assert_array_equal(row.effort[0], [1.0, -0.05, -0.01])
    assert row.saturated[0].tolist() == [True, False, True]
