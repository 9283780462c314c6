"""The error budget (rpr_flex_ros.accuracy) as tests, for every method the kernel has.

Each case (the three manipulators driven by the paper's reference, and the 3-RPR with
prismatic actuators in effort mode under the pd law, each undamped, at the damping ratio from
which the damped defaults apply, and at 0.01) runs at every 1 kHz sample of 2 s (the 0.1 s window is its first 100 samples) against
an rtol = 1e-12 reference, with a budget per quantity and window made from the reference's
peak and the model's own change r -> r + 1 (a second reference run). Both are computed once
per session and case (_case). Cost in CPU time: a case's two references 6-20 s (the 3-RPR
undamped 16 s, its closed loop 13 s), a method's run at its defaults 0.1-4 s, the
convergence check of the references 17 s (3-RPR) and 35 s (closed loop), the whole module
~150 s (9 min of wall time on a 2-core machine under a load of 6-10).
"""
import functools

import numpy as np
import pytest

from rpr_flex_ros import accuracy
from rpr_flex_ros.model import _clib, minimal, params, solver

pytestmark = pytest.mark.slow  # 2 s runs of every case against rtol = 1e-12 references

METHODS = tuple(_clib.METHODS)
DAMPINGS = (0.0, params.DAMPED_FROM, 0.01)  # undamped, where the damped defaults start, 0.01
CASES = [(name, zeta) for zeta in DAMPINGS for name in params.NAMED]
DURATION = max(accuracy.WINDOWS)


def _manipulator(name: str, zeta: float, **overrides):
    return params.load(name, {"model.damping_ratio": zeta, **overrides})


@functools.lru_cache(maxsize=None)
def _case(name: str, zeta: float):
    """(reference Result, Budget) of a case: the reference and its r + 1 twin, once."""
    m = _manipulator(name, zeta)
    ref, _ = accuracy.stepped(accuracy.reference_manipulator(m), DURATION)
    refined, _ = accuracy.stepped(accuracy.reference_manipulator(m, extra_modes=1), DURATION)
    return ref, accuracy.Budget.of(ref, refined)


def _outside(res, ref, budget, fraction: float = 1.0) -> dict:
    """(quantity, window) -> (error, allowed) wherever the error exceeds fraction x budget."""
    err = accuracy.errors(res, ref)
    return {k: (err[k], fraction * budget.limit[k]) for k in err
            if not err[k] <= fraction * budget.limit[k]}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name, zeta", CASES)
def test_default_tolerances_hold_the_budget(name, zeta, method):
    # Each method at its default tolerances for the damping regime (params.METHOD_TOLERANCES),
    # stepped at 1 kHz as the simulator node and the closed loop step it: every quantity
    # within its budget over both windows. Observed worst ratios: test output, and
    # benchmarks/bench_accuracy.py beside the candidates the defaults were picked from.
    ref, budget = _case(name, zeta)
    res, _ = accuracy.stepped(_manipulator(name, zeta, **{"solver.method": method}), DURATION)
    err = accuracy.errors(res, ref)
    worst = max((err[k] / budget.limit[k], k) for k in err)
    print(f"\n{name} zeta {zeta:g} {method}: worst error / budget {worst[0]:.3f} {worst[1]}")
    assert not _outside(res, ref, budget)


def test_the_budget_is_the_models_own_change():
    # The budget's basis, computed here, reproduces the independent measurement on the
    # undamped 3-RPR: r = 3 -> 4 changes the force on rho_1 by 1.1 N over 0.1 s and 4.4 N over
    # 2 s (so its budget is 0.11 N and 0.44 N, above 0.1 % of its 91 N peak).
    _, budget = _case("3rpr", 0.0)
    assert budget.model["load rho_1", 0.1] == pytest.approx(1.1, rel=0.05)
    assert budget.model["load rho_1", 2.0] == pytest.approx(4.4, rel=0.05)
    assert budget.peak["load rho_1", 2.0] == pytest.approx(91, rel=0.02)
    assert budget.limit["load rho_1", 2.0] == pytest.approx(0.44, rel=0.05)
    assert budget.limit["deviation", 0.1] == 1e-7


@pytest.mark.parametrize("name", ["3rpr", "3rpr_prismatic"])
def test_the_reference_is_converged(name):
    # The rtol = 1e-12 reference against a tighter run of the same method (rtol 1e-13) and
    # against the other method (Radau IIA at 1e-8: another scheme, implicit, order 5): both far
    # inside the budget, so the errors measured against the reference are the runs' own.
    # Undamped (the ringing link modes are the hardest to converge), the prescribed 3-RPR and
    # the closed loop. Observed (3-RPR): 6e-8 and 2.2e-5 of the budget.
    ref, budget = _case(name, 0.0)
    tighter, _ = accuracy.stepped(_manipulator(name, 0.0, **{
        "solver.method": "dop853", "solver.rtol": 1e-13, "solver.atol": 1e-15}), DURATION)
    assert not _outside(tighter, ref, budget, 1e-4)
    other, _ = accuracy.stepped(_manipulator(name, 0.0, **{
        "solver.method": "radau", "solver.rtol": 1e-8, "solver.atol": 1e-10}), DURATION)
    assert not _outside(other, ref, budget, 1e-3)


@pytest.mark.parametrize("method", METHODS)
def test_a_finer_output_grid_moves_the_trajectory_within_the_budget(method):
    # Steps end on the output times for every method (the drive is a quintic per output
    # interval), so a 10 kHz grid caps the step at 0.1 ms: the 1 kHz samples of that run may
    # move, but by less than the budget (observed 1 % of it for dop853, 0.2 % for radau on
    # the undamped 3-RPR at the defaults), and stay within the budget of the reference.
    ref, budget = _case("3rpr", 0.0)
    m = _manipulator("3rpr", 0.0, **{"solver.method": method})
    coarse = solver.simulate(m, DURATION, accuracy.RATE)
    fine = solver.simulate(m, DURATION, 10 * accuracy.RATE)
    every = slice(None, None, 10)
    sampled = solver.Result(m, fine.t[every], fine.x[every], fine.xd[every],
                            fine.multipliers[every], fine.residual[every], fine.drive[every])
    np.testing.assert_allclose(sampled.t, coarse.t, rtol=0, atol=1e-12)
    assert not _outside(sampled, coarse, budget)
    assert not _outside(sampled, ref, budget)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("mode", [0, 1])
def test_free_vibration_loses_under_0p1_percent_per_second(method, mode):
    # Drive held, no damping, no load: T + V is a constant of the motion, so whatever is lost
    # is numerical damping. From rest with link mode 1 (~180 Hz family) or 2 (the ~830 Hz
    # cluster) of every link displaced, default tolerances, 1 s: the loss must stay below
    # 0.1 % (an L-stable method with steps set by a loose tolerance damps the link modes).
    # The 2.6 kHz cluster of mode 3 is outside the contract: the budget lets a method damp
    # what r -> r + 1 changes more than it.
    m = params.load("3rpr", {"trajectory.frequency": 0.0, "solver.method": method})
    eta0 = np.zeros((m.n, m.r))
    eta0[:, mode] = 1e-3 if mode == 0 else 1.6e-4  # equal strain energy: k_2 / k_1 = 39
    e = solver.simulate(m, 1.0, 1000.0, eta0=eta0).energy()
    assert e[0] > 0
    assert (e[0] - e.min()) / e[0] < 1e-3


def test_radau_is_fifth_order_on_fixed_steps():
    # Held 1-RPR in its first linearised mode (26 Hz, tip amplitude ~1e-4 m: linear regime,
    # so simplified Newton converges to rounding): with rtol = 1e-3 and a first step of a
    # whole interval, Radau takes exactly one step per output interval, so the output rate
    # sets a fixed step h. Halving h must cut the global error by 2^5 = 32 (order 5 of
    # Radau IIA); observed 31.0 and 31.8.
    m = params.load("1rpr", {"trajectory.frequency": 0.0, "solver.method": "radau",
                             "solver.rtol": 1e-3, "solver.atol": 1e-3})
    freqs, vectors = minimal.modal_analysis(m)
    eta0 = 1e-4 * vectors[:, 0] / np.abs(vectors[:, 0]).max()
    duration = 0.08  # two periods, a whole number of intervals at every rate below
    ref = solver.simulate(m.replace(solver=params.Solver(method="dop853", rtol=1e-12,
                                                         atol=1e-15)),
                          duration, 1000.0, eta0=eta0)
    err = []
    for rate in (250.0, 500.0, 1000.0):
        sim = solver.Simulation(m, eta0=eta0)
        sim.h = 1.0  # the first step spans the interval
        t = solver.time_grid(duration, rate)
        pos, vel, acc = (np.repeat(np.asarray(v)[None], len(t), 0) for v in sim.drive)
        res = sim.run_grid(t, pos, vel, acc)
        assert res.stats["accepted"] == len(t) - 1 and res.stats["rejected"] == 0
        stride = int(round(1000.0 / rate))
        err.append(np.abs(res.tip_deflection - ref.tip_deflection[::stride]).max())
    ratios = np.array(err[:-1]) / np.array(err[1:])
    print(f"\nfixed-step errors {err}, ratios {ratios}")
    np.testing.assert_allclose(ratios, 32.0, rtol=0.1)
