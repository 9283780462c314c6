"""Accuracy/cost curve of each integrator: the figures its default tolerances were set from.

    .venv/bin/python benchmarks/bench_accuracy.py [--manipulator 3rpr] [--durations 0.1 2]
        [--pairs 1e-6:5e-8 ...] [--set model.damping_ratio=0.02]

For each method (solver.method) and tolerance (rtol = atol, or the rtol:atol pairs given), a
batch run at 1 kHz from the
built-in reference against an rtol = 1e-12 DOP853 run: the largest error of the deviation
(m), the actuator loads (N, N m) and the tip rates (m/s) over every sample, the right-hand
side evaluations, LU factorisations and Jacobians, and the CPU time. Then the energy lost
per second in free vibration (drive held, no damping, from rest with the first link mode of
every link displaced, as test_accuracy.py). Figures only: nothing here asserts.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rpr_flex_ros.model import params, solver

TOLERANCES = {"dop853": (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8),
              "radau": (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)}


def errors(res, ref) -> dict:
    k = len(res.t)
    return {"deviation_m": np.abs(res.deviation - ref.deviation[:k]).max(),
            "actuator": np.abs(res.actuator - ref.actuator[:k]).max(),
            "tip_rate_m_s": np.abs(res.tip_rate - ref.tip_rate[:k]).max()}


def free_vibration_loss(name: str, method: str, tol: float | None, duration: float = 1.0):
    """Relative energy loss per second, drive held, link mode 1 displaced by 1 mm."""
    over = {"trajectory.frequency": 0.0, "solver.method": method}
    if tol is not None:
        over.update({"solver.rtol": tol, "solver.atol": tol})
    m = params.load(name, over)
    eta0 = np.zeros((m.n, m.r))
    eta0[:, 0] = 1e-3
    res = solver.simulate(m, duration, 1000.0, eta0=eta0)
    e = res.energy()
    return (e[0] - e[-1]) / e[0] / duration


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manipulator", default="3rpr", choices=params.MANIPULATORS)
    ap.add_argument("--durations", type=float, nargs="+", default=[0.1, 2.0])
    ap.add_argument("--methods", nargs="+", default=list(TOLERANCES))
    ap.add_argument("--tolerances", type=float, nargs="+", help="default: a decade sweep")
    ap.add_argument("--pairs", nargs="+", metavar="RTOL:ATOL",
                    help="(rtol, atol) pairs in place of rtol = atol")
    ap.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE",
                    help="manipulator overrides for every run, e.g. model.damping_ratio=0.02")
    ap.add_argument("--no-energy", action="store_true", help="skip the free vibration")
    args = ap.parse_args()
    name = args.manipulator
    extra = dict(item.split("=", 1) for item in args.set)
    extra = {k: float(v) for k, v in extra.items()}
    ref = solver.simulate(params.load(name, {**extra, "solver.method": "dop853",
                                             "solver.rtol": 1e-12, "solver.atol": 1e-14}),
                          max(args.durations), 1000.0)
    print(f"{name}: errors against DOP853 rtol = 1e-12 at every 1 kHz sample")
    print(f"{'method':>7} {'rtol':>6} {'atol':>6} {'T s':>5} {'deviation m':>12} {'actuator':>10} "
          f"{'tip rate':>10} {'rhs':>8} {'LU':>6} {'jac':>5} {'CPU s':>7}")
    for method in args.methods:
        pairs = ([tuple(float(x) for x in p.split(":")) for p in args.pairs] if args.pairs
                 else [(tol, tol) for tol in args.tolerances or TOLERANCES[method]])
        for rtol, atol in pairs:
            m = params.load(name, {**extra, "solver.method": method, "solver.rtol": rtol,
                                   "solver.atol": atol})
            for duration in args.durations:
                t0 = time.process_time()
                res = solver.simulate(m, duration, 1000.0)
                cpu = time.process_time() - t0
                e, s = errors(res, ref), res.stats
                print(f"{method:>7} {rtol:6.0e} {atol:6.0e} {duration:5.2g} {e['deviation_m']:12.2e} "
                      f"{e['actuator']:10.2e} {e['tip_rate_m_s']:10.2e} {s['evaluations']:8d} "
                      f"{s['factorisations']:6d} {s['jacobians']:5d} {cpu:7.3f}", flush=True)
    if args.no_energy:
        return 0
    print("free vibration, energy loss per second (default tolerances unless given):")
    for method in args.methods:
        for tol in (None, *(args.tolerances or TOLERANCES[method])):
            loss = free_vibration_loss(name, method, tol)
            print(f"{method:>7} {'default' if tol is None else f'{tol:.0e}':>7} "
                  f"{loss * 100:+.2e} %/s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
