"""The exponential integrator (solver.method: exprb, kernel/exprb*.c): its phi-functions
against scipy, its order on fixed steps (prescribed drive; across the zero-order-hold steps
of a closed loop in effort mode), the error against the tolerance, energy in free vibration
with steps longer than the link modes' periods, batch = stepping with several steps per
interval, and one step per 1 kHz sample inside the error budget."""
import numpy as np
import pytest
import scipy.linalg

from rpr_flex_ros.model import _clib, params, solver
from rpr_flex_ros.model.trajectory import driving

_phi = _clib.declare("rpr_phi_functions", _clib.LONG, _clib.F64, _clib.LONG, _clib.DBL,
                     _clib.LONG, _clib.F64W, _clib.F64W)

# fixed steps: a tolerance the estimate never exceeds, and a first step of a whole interval,
# so that every output interval is one step
FIXED = {"solver.method": "exprb", "solver.rtol": 1e-3, "solver.atol": 1.0}
TIGHT = {"solver.method": "dop853", "solver.rtol": 1e-12, "solver.atol": 1e-14}


def _scipy_phis(a: np.ndarray, p: int) -> list:
    """phi_1..phi_p of a from the exponential of the augmented matrix [[a, I, 0..], [0, 0, I],
    ..] (Sidje 1998): its first block row is [e^a, phi_1(a), .., phi_p(a)]."""
    n = len(a)
    big = np.zeros(((p + 1) * n,) * 2)
    big[:n, :n] = a
    for k in range(p):
        big[k * n:(k + 1) * n, (k + 1) * n:(k + 2) * n] = np.eye(n)
    e = scipy.linalg.expm(big)
    return [e[:n, k * n:(k + 1) * n] for k in range(1, p + 1)]


def _oscillator(n: int, radius: float, rng) -> np.ndarray:
    """A real matrix with eigenvalues near the imaginary axis up to |lambda| = radius (the
    link modes) and a little non-normality."""
    a = rng.standard_normal((n, n))
    a = a - a.T + 0.1 * rng.standard_normal((n, n))
    return a * radius / np.abs(np.linalg.eigvals(a)).max()


@pytest.mark.parametrize("case", ["stiff", "small", "defective"])
def test_phi_functions_equal_scipys(case):
    # The kernel's phi_1..phi_5 of h A and h A / 2 (scaling and squaring on vectors) against
    # scipy's expm of the augmented matrix, to rounding (observed <= 8e-15 relative; the
    # bound allows the ~40 products of the doublings). "stiff": |h lambda| = 30, five
    # doublings, the 2.6 kHz mode at h = 2 ms; "small": no scaling; "defective": a Jordan
    # block at 0 (free rigid motion: q'' = 0) beside a rotation, where an eigenvector route
    # fails.
    rng = np.random.default_rng(7)
    if case == "defective":
        a = np.zeros((6, 6))
        a[0, 1] = a[1, 2] = 1.0
        a[3:5, 3:5] = [[0.0, 20.0], [-20.0, 0.0]]
        a[5, 5] = -3.0
        a[0, 4] = 2.0
    else:
        a = _oscillator(18, 30.0 if case == "stiff" else 0.3, rng)
    n, p = len(a), 5
    out, half = np.zeros((p, n, n)), np.zeros((p, n, n))
    assert _phi(np.ascontiguousarray(a), n, 1.0, p, out, half) == _clib.STATUS["ok"]
    for got, ref in ((out, _scipy_phis(a, p)), (half, _scipy_phis(a / 2, p))):
        for k in range(p):
            assert np.abs(got[k] - ref[k]).max() < 1e-13 * np.abs(ref[k]).max()


def _fixed_step_errors(rates, duration):
    """Max error over the run of the coordinates X and of the actuator loads, exprb with one
    step per output interval at each rate, against DOP853 rtol 1e-12 at the finest rate."""
    top = max(rates)
    ref = solver.simulate(params.load("3rpr", TIGHT), duration, top)
    m = params.load("3rpr", FIXED)
    out = []
    for rate in rates:
        sim = solver.Simulation(m)
        sim.h = 1.0
        t = solver.time_grid(duration, rate)
        res = sim.run_grid(t, *driving(m, t))
        assert res.stats["accepted"] == len(t) - 1 and res.stats["rejected"] == 0
        stride = int(round(top / rate))
        out.append((np.abs(res.x - ref.x[::stride]).max(),
                    np.abs(res.actuator[:, 0] - ref.actuator[::stride, 0]).max()))
    return np.array(out)


def _slope(rates, errors) -> float:
    """Least-squares slope of log(error) over log(h): the empirical order."""
    return float(np.polyfit(np.log(1.0 / np.asarray(rates)), np.log(errors), 1)[0])


def test_order_on_fixed_steps():
    # exprb43 is of order 4 (Hochbruck, Ostermann & Schweitzer 2009). 3-RPR on its circle,
    # 0.1 s, one step per output interval. Once the steps resolve the 2.6 kHz mode
    # (h <= 0.25 ms, |h omega| <= 4) the fitted order of the coordinates is 4 (observed
    # 4.2). With the steps the method is for, 4 ms .. 0.5 ms (|h omega| = 67 .. 8), the
    # projection and the configuration-dependent frequencies leave it lower and irregular
    # from one halving to the next: observed 3.3 for the coordinates (pairwise 3.1, 2.2,
    # 5.0) and 2.0 for the force on rho_1 (1.7, 1.8, 2.5), a multiplier that carries the
    # stiff modes; at least 3 and 1.5 are required.
    fine = (4000.0, 8000.0, 16000.0)
    err = _fixed_step_errors(fine, 0.1)
    order = _slope(fine, err[:, 0])
    print(f"\nfixed steps 0.25 .. 0.0625 ms: coordinate errors {err[:, 0]}, order {order:.2f}")
    assert 3.7 < order < 4.6
    coarse = (250.0, 500.0, 1000.0, 2000.0)
    err = _fixed_step_errors(coarse, 0.1)
    orders = _slope(coarse, err[:, 0]), _slope(coarse, err[:, 1])
    print(f"fixed steps 4 .. 0.5 ms: coordinate errors {err[:, 0]}, load errors (N) "
          f"{err[:, 1]}, orders {orders[0]:.2f}, {orders[1]:.2f}")
    assert orders[0] > 3.0 and orders[1] > 1.5


# joint-space PD on the three cylinders of the 3-RPR prismatic (the project's rho gains)
KP, KD = 2.0e4, 2.0e2  # N/m, N s/m


def _held_pd_run(m, control_rate, substeps, duration):
    """The effort-mode closed loop: at each control sample a PD effort on rho_1..3 toward
    their start, held (zero-order hold) over `substeps` equal integrator intervals. Returns
    the coordinates and the efforts at the control samples."""
    sim = solver.Simulation(m)
    if m.solver.method == "exprb":
        sim.h = 1.0
    rho0 = sim.y[:3].copy()
    half = len(sim.y) // 2
    xs, us = [sim.y[:half].copy()], []
    rate = control_rate * substeps
    for k in range(int(round(duration * control_rate))):
        u = -KP * (sim.y[:3] - rho0) - KD * sim.y[half:half + 3]
        us.append(u)
        for s in range(1, substeps + 1):
            row = sim.advance((k * substeps + s) / rate, effort=u)
        xs.append(row.x[0])
    return np.array(xs), np.array(us), sim.stats


def test_order_across_zero_order_hold_steps_in_effort_mode():
    # A held effort enters the linear part exactly, so the jumps of the effort at every
    # 1 kHz sample (where every step ends) cost no order: the 3-RPR prismatic under a PD
    # at 1 kHz, integrated with 1, 2, 4, 8 steps per sample against DOP853 rtol 1e-12 at 16
    # steps per sample, 0.1 s. Fitted order of the coordinates and of the efforts the loop
    # computes from them: observed 3.9 and 3.8 (pairwise 3.2 .. 4.2).
    base = {"actuation.mode": "effort"}
    ref_x, ref_u, _ = _held_pd_run(params.load("3rpr_prismatic", {**base, **TIGHT}), 1000.0,
                                   16, 0.1)
    m = params.load("3rpr_prismatic", {**base, **FIXED})
    err = []
    for substeps in (1, 2, 4, 8):
        x, u, stats = _held_pd_run(m, 1000.0, substeps, 0.1)
        assert stats["accepted"] == 100 * substeps and stats["rejected"] == 0
        err.append((np.abs(x - ref_x).max(), np.abs(u - ref_u).max()))
    err = np.array(err)
    rates = 1000.0 * np.array([1, 2, 4, 8])
    orders = _slope(rates, err[:, 0]), _slope(rates, err[:, 1])
    print(f"\nacross ZOH steps: coordinate errors {err[:, 0]}, effort errors (N) {err[:, 1]}, "
          f"orders {orders[0]:.2f}, {orders[1]:.2f}")
    assert 3.5 < orders[0] < 4.5 and 3.3 < orders[1] < 4.5


def test_error_falls_with_the_tolerance(reference_run):
    # The step follows the tolerance (the embedded estimate is of order 3: h ~ tol^(1/4),
    # the order-4 solution's error ~ h^4 ~ tol): the 3-RPR's force on rho_1 over 0.1 s at
    # rtol = 1e-4, 1e-5, 1e-6 (atol = rtol / 100) against the rtol = 1e-12 reference must
    # fall by 5 .. 50x per decade (observed 11x, 25x).
    ref = reference_run("3rpr", 0.1)
    err = []
    for rtol in (1e-4, 1e-5, 1e-6):
        m = params.load("3rpr", {"solver.method": "exprb", "solver.rtol": rtol,
                                 "solver.atol": rtol / 100})
        res = solver.simulate(m, 0.1, 1000.0)
        err.append(np.abs(res.actuator[:, 0] - ref.actuator[:, 0]).max())
    ratios = np.array(err[:-1]) / np.array(err[1:])
    print(f"\nload errors {err} N, ratios per decade {ratios}")
    assert np.all((ratios > 5) & (ratios < 50))


@pytest.mark.parametrize("mode, amplitude", [(0, 1e-3), (1, 2e-4), (2, 5e-5)])
def test_free_vibration_keeps_its_energy_with_one_step_per_sample(mode, amplitude):
    # Drive held, no damping, no load: T + V is constant. Fixed 1 ms steps span 0.2 periods
    # of mode 1 (~180 Hz), 1.2 of mode 2 (~830 Hz), 2.6 of mode 3 (~2.6 kHz): the
    # linearisation's oscillation is integrated exactly, so the energy must stay within
    # 0.1 % over 1 s (issue 20) all the same. Observed 1.6e-4, 3.9e-5, 3.6e-6.
    m = params.load("3rpr", {"trajectory.frequency": 0.0, **FIXED})
    eta0 = np.zeros((m.n, m.r))
    eta0[:, mode] = amplitude
    sim = solver.Simulation(m, eta0=eta0)
    sim.h = 1.0
    t = solver.time_grid(1.0, 1000.0)
    pos, vel, acc = (np.repeat(np.asarray(v)[None], len(t), 0) for v in sim.drive)
    res = sim.run_grid(t, pos, vel, acc)
    assert res.stats["accepted"] == 1000 and res.stats["rejected"] == 0
    e = res.energy()
    assert e[0] > 0
    assert np.abs(e - e[0]).max() / e[0] < 1e-3


def test_batch_equals_stepping_with_several_steps_per_interval():
    # At rtol 1e-6 exprb splits every 1 kHz interval into several steps and rejects some:
    # the step it continues with is carried between the stepping API's calls, so stepping
    # and the batch run over the same grid are the same numbers, bit for bit.
    m = params.load("3rpr", {"solver.method": "exprb", "solver.rtol": 1e-6,
                             "solver.atol": 1e-8})
    batch = solver.simulate(m, 0.02, 1000.0)
    assert batch.stats["accepted"] > 2 * 20 and batch.stats["rejected"] > 0
    sim = solver.Simulation(m)
    steps = [sim.advance(k / 1000.0) for k in range(1, 21)]
    np.testing.assert_array_equal([s.x[0] for s in steps], batch.x[1:])
    np.testing.assert_array_equal([s.multipliers[0] for s in steps], batch.multipliers[1:])
    assert sim.stats == batch.stats


def test_one_step_per_sample_inside_the_budget(reference_run):
    # The point of the method: at its default tolerances the 3-RPR's run takes about one
    # step per 1 kHz sample (observed 2.2 % more: a few intervals split, and the first
    # one's steps grow from Simulation's 1e-5 s by the controller's 10x) and stays inside
    # issue 20's budget for the
    # undamped 3-RPR: platform deviation 1e-7 m over 0.1 s and 1e-6 m over 2 s, force on
    # rho_1 0.11 N and 0.44 N (one tenth of its change when r = 3 -> 4). Observed 3.0e-8 m,
    # 1.4e-7 m, 0.032 N, 0.037 N.
    ref = reference_run("3rpr", 2.0)
    res = solver.simulate(params.load("3rpr", {"solver.method": "exprb"}), 2.0, 1000.0)
    print(f"\nsteps {res.stats}")
    assert res.stats["accepted"] <= 1.05 * 2000 and res.stats["rejected"] <= 20
    for window in (0.1, 2.0):
        a, b = res.window(window), ref.window(window)
        print(f"{window} s: deviation {np.abs(a.deviation - b.deviation).max():.3g} m, "
              f"force {np.abs(a.actuator[:, 0] - b.actuator[:, 0]).max():.3g} N")
    for window, deviation, force in ((0.1, 1e-7, 0.11), (2.0, 1e-6, 0.44)):
        a, b = res.window(window), ref.window(window)
        assert np.abs(a.deviation - b.deviation).max() < deviation
        assert np.abs(a.actuator[:, 0] - b.actuator[:, 0]).max() < force
