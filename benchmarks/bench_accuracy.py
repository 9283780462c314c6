"""The error budget per method x tolerance x damping, beside the model's own uncertainty.

    .venv/bin/python benchmarks/bench_accuracy.py [--manipulators 3rpr ...] [--dampings 0 0.01]
        [--methods dop853 radau] [--pairs 1e-6:1e-6 ...] [--detail] [--pick] [--json]
        [--output-rates 1000 10000] [--no-energy]

For each manipulator and damping ratio (model.damping_ratio): the budget of every quantity
and window (rpr_flex_ros.accuracy: the reference's peak, the model's change r -> r + 1 and
damping zeta -> zeta + 0.001 beside it), then for each method (every one the kernel has,
_clib.METHODS) and tolerance pair the run the budget is checked on (the stepping API at 1 kHz
over 2 s; effort mode: the pd law in the loop): its worst error / budget ratio per window
(<= 1 holds the budget), the right-hand sides per simulated second and the stepping
real-time factor by CPU time (time.process_time). --detail prints every ratio; --pick ends
with the cheapest candidate (least stepping CPU on the 3-RPR) holding the budget on every
manipulator, per damping regime: how the defaults (params.METHOD_TOLERANCES) are chosen.
--output-rates: the same run on a finer output grid, sampled back to 1 kHz, against the
1 kHz run (how each method treats output times). Last, the energy lost per second in free
vibration. Figures only: nothing here asserts (test/test_accuracy.py does).
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np

from page_rows import emit, row, tol
from rpr_flex_ros import accuracy
from rpr_flex_ros.model import _clib, params, solver

DURATION = max(accuracy.WINDOWS)
# candidates per method: rtol:atol pairs (the defaults are added)
CANDIDATES = {"dop853": ("1e-5:1e-5", "1e-6:1e-6", "1e-6:5e-8", "1e-7:1e-7"),
              "radau": ("1e-4:1e-4", "1e-5:1e-5", "1e-6:1e-6", "1e-7:1e-7"),
              "exprb": ("1e-3:3e-4", "1e-3:1e-4", "1e-3:5e-5", "1e-4:1e-5")}
DEFAULT_CANDIDATES = ("1e-5:1e-5", "1e-6:1e-6", "1e-7:1e-7")  # a method not listed above
DAMPING_STEP = 0.001  # the model's uncertainty in zeta the table shows beside r -> r + 1
CPU_TIE = 0.05  # --pick: candidates within 5 % of the cheapest CPU time count as equal


def with_damping(m, zeta: float):
    return m.replace(model=replace(m.model, damping_ratio=zeta))


def with_tolerances(m, method: str, rtol: float | None, atol: float | None):
    return m.replace(solver=replace(m.solver, method=method, rtol=rtol, atol=atol))


def case_budget(m):
    """(reference Result, Budget, the damping change per (quantity, window)) of a case."""
    ref, _ = accuracy.stepped(accuracy.reference_manipulator(m), DURATION)
    refined, _ = accuracy.stepped(accuracy.reference_manipulator(m, extra_modes=1), DURATION)
    damped, _ = accuracy.stepped(accuracy.reference_manipulator(
        with_damping(m, m.model.damping_ratio + DAMPING_STEP)), DURATION)
    return ref, accuracy.Budget.of(ref, refined), accuracy.errors(damped, ref)


def print_budget(title: str, budget, damping_change) -> None:
    print(f"\n{title}: budget per quantity (max over the 1 kHz samples of the window)")
    print(f"{'quantity':<16}{'unit':<5}{'T s':>5}{'peak':>11}{'r->r+1':>11}"
          f"{'zeta+' + str(DAMPING_STEP):>11}{'budget':>11}")
    for (name, window), limit in budget.limit.items():
        print(f"{name:<16}{budget.units[name]:<5}{window:>5.2g}"
              f"{budget.peak[name, window]:>11.3g}{budget.model[name, window]:>11.3g}"
              f"{damping_change[name, window]:>11.3g}{limit:>11.3g}")


def pair(text: str) -> tuple[float, float]:
    """'1e-6:5e-8' -> (1e-6, 5e-8), an argparse type."""
    try:
        rtol, atol = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected RTOL:ATOL, e.g. 1e-6:5e-8")
    return rtol, atol


def candidates(methods, pairs) -> list[tuple[str, float | None, float | None]]:
    """(method, rtol, atol): the pairs given, else each method's CANDIDATES (rtol, atol None:
    its default, params.METHOD_TOLERANCES, which may depend on the damping)."""
    out = []
    for method in methods:
        listed = pairs or [pair(p) for p in CANDIDATES.get(method, DEFAULT_CANDIDATES)]
        out += [(method, None, None)] if not pairs else []
        out += [(method, rtol, atol) for rtol, atol in listed]
    return out


def evaluate(m, ref, budget) -> dict:
    res, cpu = accuracy.stepped(m, DURATION)
    _, rtol, atol = m.solver.settings(m.model.damping_ratio)
    err = accuracy.errors(res, ref)
    ratio = {key: err[key] / budget.limit[key] for key in err}
    worst = {w: max(((r, k[0]) for k, r in ratio.items() if k[1] == w)) for w in accuracy.WINDOWS}
    return {"rtol": rtol, "atol": atol,
            "error": err, "ratio": ratio, "worst": worst, "holds": all(r <= 1 for r in ratio.values()),
            "rhs_per_s": res.stats["evaluations"] / DURATION, "rtf_cpu": DURATION / cpu,
            "cpu_s": cpu}


def print_row(method: str, row: dict, detail: bool) -> None:
    worst = "  ".join(f"{w:g} s {r:6.3f} ({q})" for w, (r, q) in row["worst"].items())
    print(f"{method:>7} {row['rtol']:6.0e} {row['atol']:6.0e} {row['rhs_per_s']:9.0f} "
          f"{row['rtf_cpu']:7.1f} {'yes' if row['holds'] else 'NO':>5}  {worst}", flush=True)
    if detail:
        for (name, window), r in row["ratio"].items():
            print(f"{'':>16}{name:<16}{window:>5.2g} s  error {row['error'][name, window]:9.3g}"
                  f"  / budget {r:7.3f}")


def output_rate(m, ref, budget, rate: float) -> dict:
    """The batch run of m on a grid of `rate` Hz sampled back to the 1 kHz one, against the
    1 kHz run (prescribed) and against the reference: (quantity, window) -> ratio to budget,
    and the right-hand sides per simulated second."""
    stride = int(round(rate / accuracy.RATE))
    fine = solver.simulate(m, DURATION, rate)
    coarse = solver.simulate(m, DURATION, accuracy.RATE)
    keep = slice(None, None, stride)
    sampled = solver.Result(m, fine.t[keep], fine.x[keep], fine.xd[keep],
                            fine.multipliers[keep], fine.residual[keep], fine.drive[keep],
                            fine.stats)
    vs_coarse = accuracy.errors(sampled, coarse)
    vs_ref = accuracy.errors(sampled, ref)
    return {"vs_1khz": {k: v / budget.limit[k] for k, v in vs_coarse.items()},
            "vs_reference": {k: v / budget.limit[k] for k, v in vs_ref.items()},
            "rhs_per_s": fine.stats["evaluations"] / DURATION,
            "rhs_per_s_1khz": coarse.stats["evaluations"] / DURATION}


def free_vibration_loss(name: str, method: str, rtol, atol, mode: int, duration: float = 1.0):
    """Relative energy loss per second, drive held, undamped, link mode `mode` (0-based)
    of every link displaced (test_accuracy's free vibration)."""
    m = with_tolerances(params.load(name, {"trajectory.frequency": 0.0}), method, rtol, atol)
    eta0 = np.zeros((m.n, m.r))
    eta0[:, mode] = 1e-3 if mode == 0 else 1.6e-4
    e = solver.simulate(m, duration, 1000.0, eta0=eta0).energy()
    return (e[0] - e.min()) / e[0] / duration


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manipulators", nargs="+", default=list(params.NAMED),
                    choices=params.NAMED)
    ap.add_argument("--dampings", type=float, nargs="+", default=[0.0, 0.01])
    ap.add_argument("--methods", nargs="+", default=list(_clib.METHODS), choices=_clib.METHODS)
    ap.add_argument("--pairs", nargs="+", type=pair, metavar="RTOL:ATOL",
                    help="in place of the candidates")
    ap.add_argument("--detail", action="store_true", help="every ratio, not the worst")
    ap.add_argument("--pick", action="store_true",
                    help="end with the cheapest candidate holding the budget, per damping")
    ap.add_argument("--output-rates", type=float, nargs="+", default=[],
                    help="also run on these output grids (Hz), sampled back to 1 kHz")
    ap.add_argument("--no-energy", action="store_true", help="skip the free vibration")
    ap.add_argument("--json", action="store_true", help="the rows as JSON at the end")
    ap.add_argument("--page-rows", action="store_true",
                    help="end with the runs as performance page rows (page_rows.py)")
    args = ap.parse_args()
    runs = candidates(args.methods, args.pairs)
    table = []
    for zeta in args.dampings:
        for name in args.manipulators:
            m = with_damping(params.load(name), zeta)
            ref, budget, dchange = case_budget(m)
            print_budget(f"{name}, damping ratio {zeta:g}", budget, dchange)
            print(f"{'method':>7} {'rtol':>6} {'atol':>6} {'rhs/s':>9} {'RTF cpu':>7} {'holds':>5}"
                  f"  worst error / budget per window (quantity)")
            done = set()
            for method, rtol, atol in runs:
                run = with_tolerances(m, method, rtol, atol)
                if (key := run.solver.settings(zeta)) in done:
                    continue  # a default that is also a candidate
                done.add(key)
                row = evaluate(run, ref, budget)
                print_row(method, row, args.detail)
                key = max(row["ratio"], key=row["ratio"].get)
                table.append({"manipulator": name, "damping": zeta, "method": method,
                              "default": rtol is None, "worst_key": key,
                              "model": budget.model[key], "damping_change": dchange[key],
                              "unit": budget.units[key[0]], **row})
            for rate in args.output_rates if not m.effort_mode else ():
                for method in args.methods:
                    o = output_rate(with_tolerances(m, method, None, None), ref, budget, rate)
                    print(f"{method:>7} default, output grid {rate:g} Hz sampled to 1 kHz: "
                          f"vs the 1 kHz run {max(o['vs_1khz'].values()):.3g} of the budget, "
                          f"vs the reference {max(o['vs_reference'].values()):.3g}; rhs/s "
                          f"{o['rhs_per_s']:.0f} (1 kHz: {o['rhs_per_s_1khz']:.0f})", flush=True)
    if args.pick:
        print_pick(table)
    if not args.no_energy:
        print("\nfree vibration (undamped 3-RPR, drive held), energy loss per second, defaults:")
        for method in args.methods:
            losses = [free_vibration_loss("3rpr", method, None, None, mode) for mode in (0, 1, 2)]
            print(f"{method:>7} " + "  ".join(f"mode {k + 1} {v * 100:.2e} %/s"
                                              for k, v in enumerate(losses)), flush=True)
    if args.json:
        print(json.dumps(table, default=str))
    if args.page_rows:
        emit(page_rows(table))
    return 0


def page_rows(table: list[dict]) -> list[dict]:
    """Each run's worst error beside the model's own change on the same quantity and window
    (r -> r + 1, damping + DAMPING_STEP), with its cost."""
    out = []
    for r in table:
        (quantity, window), unit = r["worst_key"], r["unit"]
        tag = " (default)" if r["default"] else ""
        out.append(row(
            f"Error budget: worst quantity of {DURATION:g} s at 1 kHz against an rtol 1e-12 "
            f"reference; budget = max(0.1 % of the peak, 0.1 x the model's change r -> r+1)",
            f"{r['manipulator']} damping {r['damping']:g}: {r['method']} "
            f"{tol(r['rtol'])}/{tol(r['atol'])}{tag}",
            f"{quantity} over {window:g} s: error {r['error'][r['worst_key']]:.3g} {unit} = "
            f"{r['worst'][window][0]:.2f} of the budget; {r['rhs_per_s']:.0f} rhs/s, stepping "
            f"RTF {r['rtf_cpu']:.1f}",
            f"model r -> r+1 {r['model']:.3g} {unit}, damping +{DAMPING_STEP:g} "
            f"{r['damping_change']:.3g} {unit}", "<= 1 of the budget",
            "benchmarks/bench_accuracy.py --manipulators 3rpr"))
    return out


def print_pick(table: list[dict]) -> None:
    """Per damping: each candidate's stepping CPU on the 3-RPR and its worst error / budget
    over every manipulator; the cheapest that holds everywhere is the default to pick (of
    those within CPU_TIE of it, CPU noise on a loaded machine, the one with most margin)."""
    print("\ncandidates per damping regime: 3-RPR stepping CPU (2 s at 1 kHz), worst ratio "
          "over every manipulator and window")
    for zeta in sorted({r["damping"] for r in table}):
        rows = [r for r in table if r["damping"] == zeta]
        keys = sorted({(r["method"], r["rtol"], r["atol"]) for r in rows})
        found = []
        for key in keys:
            same = [r for r in rows if (r["method"], r["rtol"], r["atol"]) == key]
            worst = max(max(r["ratio"].values()) for r in same)
            cpu = [r["cpu_s"] for r in same if r["manipulator"] == "3rpr"]
            found.append((cpu[0] if cpu else float("inf"), worst, key))
        for cpu, worst, (method, rtol, atol) in sorted(found):
            print(f"  damping {zeta:g}: {method:>7} {rtol:.0e}/{atol:.0e}  CPU {cpu:6.3f} s  "
                  f"worst {worst:6.3f} {'holds' if worst <= 1 else 'outside the budget'}")
        good = [f for f in sorted(found) if f[1] <= 1]
        if good:  # within CPU_TIE of the cheapest, the larger margin wins
            method, rtol, atol = min((f for f in good if f[0] <= (1 + CPU_TIE) * good[0][0]),
                                     key=lambda f: f[1])[2]
            print(f"  -> damping {zeta:g}: pick {method} rtol {rtol:.0e}, atol {atol:.0e}")
    sys.stdout.flush()


if __name__ == "__main__":
    raise SystemExit(main())
