"""The exponential integrator beside the other two: stepping speed, right-hand sides, budget.

    .venv/bin/python benchmarks/bench_exprb.py [--repeat 3] [--dampings 0 0.01] [--page-rows]

For each damping ratio (model.damping_ratio) and each method (exprb, dop853, radau, each at
its default tolerances for the regime), on the run the error budget is checked on
(rpr_flex_ros.accuracy.stepped: the stepping API at 1 kHz over 2 s; the 3-RPR on its
circle, and the 3-RPR prismatic in effort mode under the pd law, one kernel call per
control sample): the real-time factor by CPU time (time.process_time, best of --repeat:
robust to a loaded machine, the figure to compare), steps, right-hand sides per simulated s
and per 1 kHz sample, exprb's Jacobians and phi-function preparations per step, and the
worst error / budget over every quantity and window (<= 1 holds the budget; the budget of
rpr_flex_ros.accuracy, from the rtol = 1e-12 reference and its r + 1 modes). Figures only:
nothing here asserts a time (test/test_exprb.py and test/test_accuracy.py hold the rest).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from page_rows import emit, row  # noqa: E402

from rpr_flex_ros import accuracy
from rpr_flex_ros.model import params

METHODS = ("exprb", "dop853", "radau")
CASES = (("3rpr", {}), ("3rpr_prismatic", {"actuation.mode": "effort"}))


def figures(m, repeat: int, ref, budget) -> dict:
    """The stepped run of m: best CPU time, counters, worst error / budget."""
    cpu, res = float("inf"), None
    for _ in range(repeat):
        res, took = accuracy.stepped(m, accuracy.WINDOWS[-1])
        cpu = min(cpu, took)
    err = accuracy.errors(res, ref)
    worst = max((err[k] / budget.limit[k], k) for k in err)
    return {"cpu": cpu, "stats": res.stats, "worst": worst}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dampings", type=float, nargs="+", default=[0.0, 0.01])
    ap.add_argument("--page-rows", action="store_true",
                    help="end with exprb beside dop853 as performance page rows (page_rows.py)")
    args = ap.parse_args(argv)
    rows = []
    duration = accuracy.WINDOWS[-1]
    samples = round(duration * accuracy.RATE)
    print(f"stepping at {accuracy.RATE:g} Hz over {duration:g} s, each method at its default "
          f"tolerances; RTF by CPU time (best of {args.repeat}); worst error / budget over "
          f"{', '.join(f'{w:g} s' for w in accuracy.WINDOWS)}")
    print(f"{'case':>22} {'zeta':>5} {'method':>7} {'tolerances':>14} {'RTF':>6} "
          f"{'steps/s':>8} {'RHS/s':>8} {'RHS/sample':>10} {'jac/step':>8} {'phi/step':>8} "
          f" worst / budget")
    for zeta in args.dampings:
        for name, extra in CASES:
            m0 = params.load(name, {**extra, "model.damping_ratio": zeta})
            ref, _ = accuracy.stepped(accuracy.reference_manipulator(m0), duration)
            refined, _ = accuracy.stepped(accuracy.reference_manipulator(m0, 1), duration)
            budget = accuracy.Budget.of(ref, refined)
            rtf = {}
            for method in METHODS:
                m = params.load(name, {**extra, "model.damping_ratio": zeta,
                                       "solver.method": method})
                f = figures(m, args.repeat, ref, budget)
                st, (ratio, (what, window)) = f["stats"], f["worst"]
                _, rtol, atol = m.solver.settings(zeta)
                label = f"{name}{' effort pd' if m.effort_mode else ''}"
                print(f"{label:>22} {zeta:5.2g} {method:>7} {rtol:6.0e}/{atol:6.0e} "
                      f"{duration / f['cpu']:6.1f} {st['accepted'] / duration:8.0f} "
                      f"{st['evaluations'] / duration:8.0f} "
                      f"{st['evaluations'] / samples:10.1f} "
                      f"{st['jacobians'] / st['accepted']:8.2f} "
                      f"{st['phi'] / st['accepted']:8.2f}  {ratio:.3f} ({what}, {window:g} s)")
                rtf[method] = duration / f["cpu"]
                if method == "exprb":
                    exprb = (f"RTF {rtf[method]:.1f}, {st['evaluations'] / samples:.1f} RHS per "
                             f"sample, error / budget {ratio:.2f}")
            rows.append(row("the exponential integrator (stepping, 1 kHz, 2 s)",
                            f"{label} at damping {zeta:g}: exprb", exprb,
                            f"RTF {rtf['dop853']:.1f} dop853, {rtf['radau']:.1f} radau",
                            "error / budget <= 1",
                            "python benchmarks/bench_exprb.py"))
    if args.page_rows:
        emit(rows)


if __name__ == "__main__":
    main()
