"""The DAE solver against physics: conservation, statics, vibration, and an independent
second formulation."""
import functools
import math

import numpy as np
import pytest
from scipy.integrate._ivp import dop853_coefficients as scipy_dop853
from scipy.optimize import brentq

from rpr_flex_ros.errors import IntegrationError
from rpr_flex_ros.model import _clib, minimal, modes, params, solver
from rpr_flex_ros.model.layout import Layout


def test_tableau_equals_scipys():
    # The tableau compiled into kernel/dop853.c, bit for bit scipy's.
    s = scipy_dop853.N_STAGES
    out = np.empty(s * s + 2 * s + 2 * (s + 1))
    _clib.declare("rpr_dop853_tableau", None, _clib.F64W)(out)
    ours = np.split(out, np.cumsum([s * s, s, s, s + 1]))
    for got, theirs in zip(ours, [scipy_dop853.A[:s, :s].ravel(), scipy_dop853.B,
                                  scipy_dop853.C[:s], scipy_dop853.E3, scipy_dop853.E5]):
        np.testing.assert_array_equal(got, theirs)


def test_hermite_drive_matches_both_ends():
    start = (np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, -1.0]), np.array([2.0, 0.0, 4.0]))
    end = (np.array([1.1, -1.7, 0.4]), np.array([-0.2, 0.5, 0.0]), np.array([1.0, -3.0, 2.0]))
    from rpr_flex_ros.model.trajectory import hermite
    h = 0.05
    c = np.empty((3, 6))
    hermite(h, np.array(start), np.array(end), c)
    powers = np.arange(6)
    at = lambda tau, d: np.array([sum(c[k, p] * math.perm(p, d) * tau ** (p - d)
                                      for p in powers if p >= d) for k in range(3)])
    for d in range(3):
        np.testing.assert_allclose(at(0.0, d), start[d], atol=1e-12)
        np.testing.assert_allclose(at(h, d), end[d], rtol=1e-10, atol=1e-9)


METHODS = tuple(_clib.METHODS)  # every integrator the kernel has


@pytest.mark.parametrize("method", METHODS)
def test_batch_equals_stepping(method):
    # One kernel, same grid: the node's stepping run and the batch run are the same numbers
    # (for Radau, its Jacobian and factors are carried between the stepping calls).
    m = params.load("3rpr", {"solver.method": method})
    batch = solver.simulate(m, 0.02, 1000.0)
    sim = solver.Simulation(m)
    steps = [sim.advance(k / 1000.0) for k in range(1, 21)]
    x = np.array([s.x[0] for s in steps])
    # bit for bit: the same C operations in the same order on the same inputs
    np.testing.assert_array_equal(x, batch.x[1:])
    np.testing.assert_array_equal([s.multipliers[0] for s in steps], batch.multipliers[1:])


@pytest.mark.parametrize("method", METHODS)
def test_each_advance_is_one_kernel_call_with_its_own_counters(method):
    # The closed loop's cost per sample: advance makes one kernel call, whose counters
    # (last_call) sum to the run's (stats) over the calls, and whose CPU time is measured.
    m = params.load("3rpr_prismatic", {"solver.method": method})
    sim = solver.Simulation(m)
    calls = dict.fromkeys(_clib.STATS, 0)
    for k in range(1, 11):
        sim.advance(k / 1000.0, effort=[10.0 * k, -5.0, 0.0])  # a jump at every sample
        assert sim.last_call["accepted"] >= 1 and sim.last_call["cpu_s"] > 0
        for name in calls:
            calls[name] += sim.last_call[name]
    assert calls == sim.stats


def test_builtin_drive_in_the_kernel_equals_the_given_drive():
    # advance() without a drive computes the reference inside the kernel call; given the
    # same samples from trajectory.driving (the batch API's), the run is the same bit for bit.
    from rpr_flex_ros.model.trajectory import driving
    m = params.load("2rpr")
    builtin, given = solver.Simulation(m), solver.Simulation(m)
    for k in range(1, 11):
        a, b = builtin.advance(k / 1000.0), given.advance(k / 1000.0, driving(m, k / 1000.0))
        np.testing.assert_array_equal(a.drive, b.drive)
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.multipliers, b.multipliers)
    np.testing.assert_array_equal(builtin.y, given.y)


@functools.lru_cache(maxsize=None)
def _minimal_platform(name, duration):
    """Platform (x_p, y_p) of the minimal-coordinates run at 1 kHz (its own integrator, the
    same for every method of the DAE: computed once)."""
    m = params.load(name)
    lay = Layout(m.n, m.r)
    _, xs = minimal.simulate_minimal(m, solver.time_grid(duration, 1000.0))
    return xs[:, lay.platform][:, :2]


@pytest.mark.slow  # scipy's own integrator on the minimal coordinates
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name, duration", [("1rpr", 0.1), ("3rpr", 0.03)])
def test_two_formulations_agree(name, duration, method):
    # Minimal coordinates (closed-form closure, scipy DOP853, exact drive, no multipliers)
    # against the DAE (projection, quintic drive): both integrate to rtol ~1e-10, so the
    # platform positions must agree far inside the required 1e-6 m; 1e-9 m leaves 1e3 x
    # margin over the observed 1e-13 m (either integrator of the DAE).
    m = params.load(name, {"solver.method": method, "solver.rtol": 1e-10,
                           "solver.atol": 1e-12})
    dae = solver.simulate(m, duration, 1000.0)
    p_min = _minimal_platform(name, duration)
    dev_min = np.hypot(*(p_min - dae.reference[:, :2]).T)
    assert np.abs(p_min - dae.pose[:, :2]).max() < 1e-9
    assert np.abs(dev_min - dae.deviation).max() < 1e-9


def test_closure_residual_stays_below_1e_9_over_1_s():
    res = solver.simulate(params.load("3rpr"), 1.0, 1000.0)
    assert res.residual.max() < 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_error_is_proportional_to_the_tolerance(method, reference_run):
    # Tolerance proportionality: over the study window the deviation error against the
    # rtol = 1e-12 reference falls with rtol = atol, by at least 10x per two decades and
    # at most 1e3 x (a global error ~ C tol, C within a decade across the range). DOP853's
    # ladder starts at 1e-6: at 1e-4 its step is set by the link modes' stability bound,
    # not by the tolerance (error 1.0e-9 m, barely above 1e-6's 7.2e-10 m).
    ref = reference_run("3rpr", 0.1)
    err = {}
    for tol in ((1e-6, 1e-8) if method == "dop853" else (1e-4, 1e-6, 1e-8)):
        m = params.load("3rpr", {"solver.method": method, "solver.rtol": tol,
                                 "solver.atol": tol})
        err[tol] = np.abs(solver.simulate(m, 0.1, 1000.0).deviation - ref.deviation).max()
    for loose, tight in zip(sorted(err, reverse=True), sorted(err, reverse=True)[1:]):
        assert 10 < err[loose] / err[tight] < 1e3
    assert err[1e-8] < 1e-10


def test_converges_as_modes_are_added():
    # Rayleigh-Ritz: each added mode relaxes the link, so the max deviation rises with r by
    # shrinking increments (reported: r = 3 -> 5 changes the 1-RPR figure by ~0.11 %).
    maxima = [solver.simulate(params.load("1rpr", modes=r), 0.1, 10_000.0).deviation.max()
              for r in range(1, 6)]
    steps = np.diff(maxima)
    assert np.all(steps > 0) and np.all(np.diff(steps) < 0)
    change = (maxima[4] - maxima[2]) / maxima[2]
    print(f"\nmax deviation r = 1..5 (mm): {np.round(np.array(maxima) * 1e3, 5)}; "
          f"r = 3 -> 5: {change * 100:+.3f} %")
    assert 0 < change < 0.005


def _held(name, **extra):
    """The manipulator with its drive held at the start pose (f = 0)."""
    return params.load(name, {"trajectory.frequency": 0.0, "solver.rtol": 1e-11,
                              "solver.atol": 1e-13, **extra})


@pytest.mark.parametrize("name, axial", [("1rpr", False), ("3rpr", False), ("3rpr", True)])
def test_energy_is_conserved_with_the_drive_held(name, axial):
    # Scleronomic constraints, no damping, no load: T + V is a constant of the motion (with
    # or without the axial term, which changes T consistently in M and Q). DOP853 only:
    # rtol 1e-11 over 1 s costs Radau (order 5) minutes; its energy test is
    # test_accuracy.test_free_vibration_loses_under_0p1_percent_per_second.
    m = _held(name, **{"model.axial_velocity_term": axial, "solver.method": "dop853"})
    eta0 = np.zeros((m.n, m.r))
    eta0[:, 0], eta0[:, 1] = 2e-3, -3e-4
    res = solver.simulate(m, 1.0, 200.0, eta0=eta0)
    e = res.energy()
    assert e[0] > 0
    assert np.abs(e - e[0]).max() / e[0] < 1e-8


def _tip_flexibility(r: int) -> float:
    """sum_j psi_j(1)^2 / alpha_j^4: tip deflection per unit F l^3 / EI with r modes."""
    mi = modes.modal_integrals(r)
    return float(np.sum(mi.tip ** 2 / mi.alpha ** 4))


def test_static_tip_force_gives_the_cantilever_deflection():
    # 1-RPR held still, constant force F at P normal to link 1, modal damping: the link
    # settles to w(l) = F l^3/EI sum_j psi_j(1)^2/alpha_j^4, which is F l^3 / (3 EI) less
    # the assumed-modes truncation (r = 3: -0.14 %). The damping ratio is that of the
    # clamped-free link modes; the 26 Hz mode carrying the platform sees far less, hence
    # zeta = 1 and 2 s (the step response has then decayed below 1e-9 relative).
    m0 = params.load("1rpr")
    th = solver.Simulation(m0).y[m0.n]  # theta_1 at the start
    force = 2.0 * np.array([-math.sin(th), math.cos(th)])
    m = _held("1rpr", **{"load.force": force.tolist(), "model.damping_ratio": 1.0,
                         "solver.rtol": 1e-9, "solver.atol": 1e-11})
    res = solver.simulate(m, 2.0, 100.0)
    w = res.tip_deflection[-1, 0]
    f_l3_ei = 2.0 * m.link.length ** 3 / m.link.bending_stiffness
    assert w == pytest.approx(f_l3_ei * _tip_flexibility(m.r), rel=1e-8)
    truncation = 1.0 / 3.0 - _tip_flexibility(m.r)
    assert abs(w - f_l3_ei / 3.0) <= f_l3_ei * truncation * 1.0001
    assert truncation / (1 / 3) < 2e-3


def test_link_alone_vibrates_at_the_cantilever_frequencies():
    # Rigid motion locked and a (nearly) massless platform: f_j = alpha_j^2/(2 pi)
    # sqrt(EI / (rho_A l^4)); the 1e-9 kg platform shifts them by ~1e-8.
    m = params.load("1rpr", {"platform.mass": 1e-9, "platform.inertia": 1e-15}, modes=4)
    lk = m.link
    exact = modes.alphas(4) ** 2 * math.sqrt(
        lk.bending_stiffness / (lk.mass_per_length * lk.length ** 4)) / (2 * math.pi)
    np.testing.assert_allclose(minimal.natural_frequencies(m), exact, rtol=1e-7)
    assert exact[0] == pytest.approx(181, abs=0.5)  # PARAMETERS.md: "about 181 Hz"


def test_free_vibration_of_the_dae_oscillates_at_the_linearised_frequency():
    # Start the held 1-RPR in its first linearised mode (tiny amplitude: linear regime) and
    # time 20 periods by zero crossings of w_1(l): the DAE and the eigen-analysis agree to
    # the zero-crossing resolution (~1e-6 relative at 20 kHz sampling).
    m = _held("1rpr")
    freqs, vectors = minimal.modal_analysis(m)
    eta0 = 1e-6 * vectors[:, 0] / np.abs(vectors[:, 0]).max()
    res = solver.simulate(m, 20.5 / freqs[0], 20_000.0, eta0=eta0)
    w, t = res.tip_deflection[:, 0], res.t
    s = np.flatnonzero(np.sign(w[:-1]) != np.sign(w[1:]))
    crossings = t[s] - w[s] * (t[s + 1] - t[s]) / (w[s + 1] - w[s])
    f_sim = (len(crossings) - 1) / (2 * (crossings[-1] - crossings[0]))
    assert f_sim == pytest.approx(freqs[0], rel=1e-5)
    assert freqs[0] == pytest.approx(26, abs=0.5)  # PARAMETERS.md: "about 26 Hz"


def test_tip_mass_frequency_is_a_rayleigh_ritz_upper_bound():
    # Held 1-RPR = cantilever with a tip point mass m_p (phi_p locked, pinned at C_1):
    # 1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0, mu = m_p / m. Assumed
    # modes give upper bounds that fall with r; r = 6 within 0.05 %.
    m = params.load("1rpr")
    mu, lk = m.platform.mass / m.link.mass, m.link
    g = lambda b: 1 + math.cos(b) * math.cosh(b) + mu * b * (math.cos(b) * math.sinh(b)
                                                             - math.sin(b) * math.cosh(b))
    beta = brentq(g, 0.1, 1.875)
    exact = beta ** 2 * math.sqrt(lk.bending_stiffness / (lk.mass_per_length * lk.length ** 4)) / (2 * math.pi)
    f1 = [minimal.natural_frequencies(params.load("1rpr", modes=r))[0] for r in range(1, 7)]
    assert np.all(np.diff(f1) < 0) and f1[-1] > exact
    assert f1[-1] == pytest.approx(exact, rel=5e-4)


def test_harmonic_load_work_equals_energy_change():
    # Time-dependent F_e(t) = F_h sin(2 pi f_h t) on the held 1-RPR, no damping:
    # E(t) - E(0) = int F_e . dP/dt dt. The trapezoid at 20 kHz errs by ~(2 pi f h)^2/12
    # ~ 1e-5 of the swing for the 2.6 kHz content; bound 1e-4.
    m = _held("1rpr", **{"load.harmonic_force": [3.0, -2.0], "load.harmonic_frequency": 40.0})
    res = solver.simulate(m, 0.2, 20_000.0)
    e = res.energy() - res.energy()[0]
    pdot = res.xd[:, res.layout.platform][:, :2]
    f = np.array([3.0, -2.0])[None] * np.sin(2 * math.pi * 40.0 * res.t)[:, None]
    power = np.sum(f * pdot, 1)
    work = np.concatenate([[0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))])
    assert np.abs(e).max() > 1e-6  # the load does measurable work (~1e-5 J)
    assert np.abs(e - work).max() < 1e-4 * np.abs(e).max()


def test_passive_chain_leaving_its_stroke_stops_the_run(stroke_exit_centre):
    # The circle moved until chain 2 is within 0.05 mm of rho = l (rigid IK still inside):
    # the flexible motion pushes it over. The error names the chain, the time and the limit.
    m = params.load("2rpr", {"trajectory.centre": stroke_exit_centre})
    with pytest.raises(IntegrationError, match=r"chain 2 left its stroke, rho_2 = 0\.2\d* m "
                                               r"beyond the limit l = 0\.2 m"):
        solver.simulate(m, 0.1, 1000.0)


def test_general_geometry_four_chains_driven_through_chain_2(tmp_path):
    # n = 4 (square base, side 0.5 m) driven through chain 2: the closure holds, and the
    # deviation is |w_2(l)| of the driven link (closure of the driven chain, Eqs 18-19).
    import yaml
    data = params.load("3rpr").to_dict()
    c = 0.25
    angles = [-math.pi / 4, math.pi / 4, 3 * math.pi / 4, 5 * math.pi / 4]
    data["chains"] = [{"base_joint": [math.sqrt(2) * c * math.cos(a), math.sqrt(2) * c * math.sin(a)],
                       "attachment_angle": a} for a in angles]
    data["driven_chain"] = 2
    data["name"] = "4-RPR"
    path = tmp_path / "4rpr.yaml"
    path.write_text(yaml.safe_dump(data))
    m = params.load(str(path))
    res = solver.simulate(m, 0.05, 2000.0)
    assert m.n == 4 and res.residual.max() < 1e-9
    np.testing.assert_allclose(res.deviation, np.abs(res.tip_deflection[:, 1]), rtol=1e-9,
                               atol=1e-15)
    assert res.deviation.max() > 1e-4  # the links do deflect (0.1 mm or more)
