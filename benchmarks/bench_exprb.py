"""The exponential integrator beside DOP853: stepping speed, right-hand sides, budget errors.

    .venv/bin/python benchmarks/bench_exprb.py [--repeat 3] [--duration 2]

For each method (exprb and dop853 at their default tolerances) and each damping regime
(model.damping_ratio 0 and 0.01), on the 3-RPR: the stepping API (Simulation.advance,
dt = 1 ms over --duration s) with its real-time factor by CPU time (time.process_time, best
of --repeat: robust to a loaded machine, the figure to compare), its steps and right-hand
sides per simulated second, and the errors at every 1 kHz sample against the DOP853
rtol = 1e-12 run (platform deviation, force on rho_1, over 0.1 s and the whole run) beside
issue 20's budget for the undamped 3-RPR (1e-7 m / 0.11 N over 0.1 s, 1e-6 m / 0.44 N over
2 s; 0.1 % of the peak load is its floor in every regime). Then the in-process closed loop
(3-RPR in effort mode, PD law, 1 kHz): CPU time and right-hand sides per control sample,
both methods. Figures only: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rpr_flex_ros.control.laws import Controller, measure
from rpr_flex_ros.model import params, solver

METHODS = ("exprb", "dop853")
DAMPING = (0.0, 0.01)
BUDGET = {0.1: (1e-7, 0.11), 2.0: (1e-6, 0.44)}  # issue 20, undamped 3-RPR: m, N


def stepping(m, duration: float, repeat: int):
    """(best CPU time of the stepping loop, its Result rows, the statistics of one run)."""
    best, rows, stats = np.inf, None, None
    for _ in range(repeat):
        sim = solver.Simulation(m)
        count = int(round(duration * 1000))
        t0 = time.process_time()
        out = [sim.advance(k / 1000.0) for k in range(1, count + 1)]
        best = min(best, time.process_time() - t0)
        rows, stats = out, dict(sim.stats)
    return best, solver.concatenate([solver.Simulation(m).current(), *rows]), stats


def errors(res, ref, window: float) -> tuple[float, float]:
    a, b = res.window(window), ref.window(window)
    return (float(np.abs(a.deviation - b.deviation).max()),
            float(np.abs(a.actuator[:, 0] - b.actuator[:, 0]).max()))


def closed_loop_sample(method: str, duration: float, repeat: int) -> tuple[float, float]:
    """(CPU s per control sample, right-hand sides per sample) of the PD loop at 1 kHz."""
    m = params.load("3rpr", {"actuation.mode": "effort", "solver.method": method})
    count = int(round(duration * 1000))
    best, rhs = np.inf, 0.0
    for _ in range(repeat):
        sim, ctl = solver.Simulation(m), Controller(m, "pd", rate=1000.0)
        t0 = time.process_time()
        for k in range(1, count + 1):
            sim.advance(k / 1000.0, effort=ctl(sim.t, measure(m, sim.y)))
        best = min(best, time.process_time() - t0)
        rhs = sim.stats["evaluations"] / count
    return best / count, rhs


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s (>= 0.1)")
    args = ap.parse_args(argv)
    windows = sorted({0.1, args.duration})
    print(f"3-RPR stepping API, dt = 1 ms over {args.duration:g} s; RTF by CPU time "
          f"(best of {args.repeat}); errors against DOP853 rtol 1e-12 at every sample")
    print(f"{'method':>7} {'zeta':>5} {'RTF':>6} {'steps/s':>8} {'RHS/s':>8}  "
          + "  ".join(f"dev {w:g}s (m)  F rho_1 {w:g}s (N)" for w in windows))
    for zeta in DAMPING:
        ref_m = params.load("3rpr", {"model.damping_ratio": zeta, "solver.method": "dop853",
                                     "solver.rtol": 1e-12, "solver.atol": 1e-14})
        ref = solver.simulate(ref_m, args.duration, 1000.0)
        for method in METHODS:
            m = params.load("3rpr", {"model.damping_ratio": zeta, "solver.method": method})
            cpu, res, stats = stepping(m, args.duration, args.repeat)
            cells = []
            for w in windows:
                dev, force = errors(res, ref, w)
                cells.append(f"{dev:14.3g} {force:18.3g}")
            print(f"{method:>7} {zeta:5.2g} {args.duration / cpu:6.1f} "
                  f"{stats['accepted'] / args.duration:8.0f} "
                  f"{stats['evaluations'] / args.duration:8.0f}  " + "  ".join(cells))
        peak = np.abs(ref.actuator[:, 0]).max()
        print(f"{'':>7} {zeta:5.2g} budget floor 0.1 % of the peak force {1e-3 * peak:.3g} N")
    print("budget (undamped 3-RPR, issue 20): "
          + ", ".join(f"{w:g} s: {d:g} m, {f:g} N" for w, (d, f) in BUDGET.items()))
    print("\nclosed loop, 3-RPR effort mode, PD law, 1 kHz, one kernel call per sample:")
    for method in METHODS:
        per, rhs = closed_loop_sample(method, min(args.duration, 1.0), args.repeat)
        print(f"{method:>7}: {per * 1e6:7.1f} us CPU per sample (RTF {1e-3 / per:5.1f}), "
              f"{rhs:5.1f} right-hand sides per sample")


if __name__ == "__main__":
    main()
