"""Each integrator (solver.method) at its default tolerances against an rtol = 1e-12
reference: the accuracy the defaults are set for (params.METHOD_TOLERANCES), the energy it
keeps in free vibration, and Radau's order on fixed steps."""
import numpy as np
import pytest

from rpr_flex_ros.model import minimal, params, solver

METHODS = tuple(params.METHOD_TOLERANCES)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", params.MANIPULATORS)
def test_default_tolerances_meet_the_accuracy(name, method, reference_run):
    # Every 1 kHz sample of 2 s (the first 100 are the 0.1 s run: same grid, same start,
    # causal steps). Required: deviation within 1e-7 m, actuator force / torques within
    # 0.1 N / N m, tip rates within 1e-3 m/s; the deviation meets the tighter 2e-9 m at the
    # defaults too (observed <= 3e-10 m). The loads are the binding figure (observed
    # 0.005-0.042 N): they carry the undamped ~830 Hz link modes, whose phase over 2 s is
    # what the defaults' atol buys (DOP853 at atol 1e-6: 0.23 N).
    ref = reference_run(name, 2.0)
    res = solver.simulate(params.load(name, {"solver.method": method}), 2.0, 1000.0)
    assert np.array_equal(res.t, ref.t)
    assert np.abs(res.deviation - ref.deviation).max() < 2e-9
    assert np.abs(res.actuator - ref.actuator).max() < 0.1
    assert np.abs(res.tip_rate - ref.tip_rate).max() < 1e-3


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("mode", [0, 2])
def test_free_vibration_loses_under_0p1_percent_per_second(method, mode):
    # Drive held, no damping, no load: T + V is a constant of the motion, so whatever is lost
    # is numerical damping. From rest with link mode 1 (~180 Hz family) or 3 (~2.6 kHz) of
    # every link displaced, default tolerances, 1 s: the loss must stay below 0.1 % (an
    # L-stable method with steps set by a loose tolerance would damp the link modes away).
    # Observed relative losses: mode 1 below 1e-5 (both); mode 3 3.5e-4 (dop853; 1.3e-3 with
    # scipy's step safety factor 0.9, whose rejected steps kept it at the stability bound),
    # 4.5e-5 (radau).
    m = params.load("3rpr", {"trajectory.frequency": 0.0, "solver.method": method})
    eta0 = np.zeros((m.n, m.r))
    eta0[:, mode] = 1e-3 if mode == 0 else 5e-5  # about equal strain energy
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
