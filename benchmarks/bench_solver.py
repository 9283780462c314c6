"""Solver speed: batch and stepping real-time factors, the whole-process command, a baseline.

    .venv/bin/python benchmarks/bench_solver.py [--repeat 3] [--exudyn PYTHON] [--quick]
        [--page-only] [--page-rows]

Prints, per manipulator (r = 3, default tolerances), the wall time and real-time factor of
0.1 s and 1 s batch runs with their deviation error against an rtol = 1e-12 reference, and
of the stepping API (Simulation.advance) at dt = 1 ms over 2 s, with its real-time factor by
CPU time (time.process_time, robust to a loaded machine) and its overhead per interval: the
CPU time outside the kernel call (the kernel's time measured around each call);
then `rpr-flex simulate --manipulator 3rpr --duration 0.5`
as a whole process (best of --repeat) beside the Exudyn baseline run in the same session
(benchmarks/exudyn_3rpr.py with the interpreter given by --exudyn or $EXUDYN_PYTHON; the
issue's reference figure, 6.8 s, is shown when no Exudyn is installed); last, the start-up
cost of a process (bare interpreter, numpy, the model package) and the wall time per
right-hand-side evaluation of the compiled C kernel in a batch run; last, the performance
page's solver figures (--page-only: those alone; --page-rows: as rows for
performance_page.py): the stepping real-time factor by CPU at the default (3-RPR, dt = 1 ms
over 2 s, undamped and at damping 0.01), `rpr-flex simulate -m 3rpr` over 5 s and 0.5 s by
whole-process CPU against Exudyn's, each beside the former default, and the closed loop's
cost per sample (one kernel call: its rhs evaluations and CPU time). Figures only: nothing
here asserts a time.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXUDYN_REFERENCE_S = 6.8  # issue 2: Exudyn, 8 ANCF elements per link, 3-RPR, 0.5 s, whole process


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def batch_figures(repeat: int, durations, batch: bool = True) -> list[dict]:
    from rpr_flex_ros.model import params, solver
    rows = []
    for name in params.MANIPULATORS:
        m = params.load(name)
        ref = solver.simulate(params.load(name, {"solver.rtol": 1e-12, "solver.atol": 1e-14}),
                              1.0, 1000.0)
        for duration in durations if batch else ():
            res = solver.simulate(m, duration, 1000.0)
            err = np.abs(res.deviation - ref.deviation[:len(res.t)]).max()
            wall = best_of(lambda: solver.simulate(m, duration, 1000.0), repeat)
            rows.append({"manipulator": name, "mode": "batch", "sim_s": duration, "wall_s": wall,
                         "rtf": duration / wall, "deviation_error_m": float(err),
                         "evaluations": res.stats["evaluations"]})
        rows.append(stepping_figures(name, m, ref, repeat))
    return rows


def _timed_kernel(sim) -> tuple[list, float]:
    """Wrap the Simulation's stepping Grid.run so the CPU time inside the kernel call is
    summed into the returned one-element list; and the CPU cost of the two clock reads
    around each call (not the API's: subtracted from both sides)."""
    pair = min(_clock_pair() for _ in range(5))
    inner, run = [0.0], sim.stepper.run

    def timed(h):
        c0 = time.process_time()
        status = run(h)
        inner[0] += time.process_time() - c0 - pair
        return status
    sim.stepper.run = timed
    return inner, pair


def _clock_pair(count: int = 1000) -> float:
    c0 = time.process_time()
    for _ in range(count):
        time.process_time()
    return (time.process_time() - c0) / count


def stepping_figures(name: str, m, ref, repeat: int, duration: float = 2.0,
                     dt: float = 1e-3) -> dict:
    """Simulation.advance every dt over duration (best of repeat, CPU and wall time). The
    overhead per interval is the CPU time spent outside the kernel call (Python: the
    buffers in, the Result out), the kernel's own time measured around each call. The
    deviation error is taken at 1 s, the end of the reference."""
    from rpr_flex_ros.model import solver
    steps, k_ref = int(round(duration / dt)), int(round(1.0 / dt))
    best = {"cpu_s": float("inf"), "wall_s": float("inf"), "kernel_cpu_s": float("inf")}
    for _ in range(repeat):
        sim = solver.Simulation(m)
        inner, pair = _timed_kernel(sim)
        c0, w0 = time.process_time(), time.perf_counter()
        for k in range(1, steps + 1):
            res = sim.advance(k * dt)
            if k == k_ref:
                at_ref = res
        cpu = time.process_time() - c0 - pair * steps
        best["wall_s"] = min(best["wall_s"], time.perf_counter() - w0)
        if cpu < best["cpu_s"]:
            best["cpu_s"], best["kernel_cpu_s"] = cpu, inner[0]
    err = abs(at_ref.deviation[0] - ref.deviation[k_ref])
    return {"manipulator": name, "mode": "stepping dt=1ms", "sim_s": duration,
            "wall_s": best["wall_s"], "rtf": duration / best["wall_s"],
            "cpu_s": best["cpu_s"], "rtf_cpu": duration / best["cpu_s"],
            "overhead_us": 1e6 * (best["cpu_s"] - best["kernel_cpu_s"]) / steps,
            "deviation_error_m": float(err), "evaluations": sim.stats["evaluations"]}


def whole_process(cmd: list[str], repeat: int, env=None) -> float:
    def run():
        subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=ROOT)
    run()  # warm the disk cache
    return best_of(run, repeat)


def exudyn_baseline(python: str | None, repeat: int) -> dict:
    script = ROOT / "benchmarks" / "exudyn_3rpr.py"
    if not python or not script.exists():
        return {"wall_s": EXUDYN_REFERENCE_S, "source": "issue figure (Exudyn not installed here)"}
    out = subprocess.run([python, str(script), "--duration", "0.5"], capture_output=True,
                         text=True, check=True).stdout.strip().splitlines()[-1]
    figures = json.loads(out)
    wall = whole_process([python, str(script), "--duration", "0.5"], repeat)
    return {"wall_s": wall, "source": f"measured now ({python})", **{
        k: v for k, v in figures.items() if k != "wall_s"}}


def startup_figures(repeat: int, rows: list[dict]) -> dict:
    """Whole-process start-up (best of repeat): bare interpreter, + numpy, + the model package
    (numpy, the ctypes-loaded C kernel, YAML); and the kernel's wall time per right-hand-side
    evaluation (DOP853 stage: M, Q, Phi_q, gamma, Schur solve), from the 0.1 s batch runs."""
    py = sys.executable
    figures = {
        "python_s": whole_process([py, "-c", "pass"], repeat),
        "numpy_s": whole_process([py, "-c", "import numpy"], repeat),
        "model_s": whole_process([py, "-c", "from rpr_flex_ros.model import params, solver"],
                                 repeat),
    }
    figures["per_evaluation_us"] = {
        r["manipulator"]: 1e6 * r["wall_s"] / r["evaluations"]
        for r in rows if r["mode"] == "batch" and r["sim_s"] == 0.1}
    return figures


def child_cpu(cmd: list[str], repeat: int) -> float:
    """Whole-process CPU time (user + system, s) of a command, best of repeat."""
    import resource
    best = float("inf")
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)  # warm the disk cache
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return best


SECTION = "Solver: 3-RPR, CPU time; Exudyn (benchmarks/exudyn_3rpr.py) run in the same session"
FORMER = {"solver.method": "dop853", "solver.rtol": 1e-6, "solver.atol": 5e-8}  # before the budget


def stepping_cpu(m, duration: float, repeat: int) -> tuple[float, int]:
    """(best CPU time s, rhs evaluations) of Simulation.advance every 1 ms over duration."""
    from rpr_flex_ros.model import solver
    best, evals = float("inf"), 0
    for _ in range(repeat):
        sim = solver.Simulation(m)
        c0 = time.process_time()
        for t in solver.time_grid(duration, 1000.0)[1:]:
            sim.advance(t)
        best, evals = min(best, time.process_time() - c0), sim.stats["evaluations"]
    return best, evals


def loop_per_sample(m, duration: float) -> dict:
    """The offline closed loop (pd law, 1 kHz; control.loop.closed_loop's steps), each sample
    one kernel call: its rhs evaluations (mean, max) and kernel CPU time (mean, us)."""
    from rpr_flex_ros.control.loading import configured
    from rpr_flex_ros.control.plugin import Sensors
    from rpr_flex_ros.model import solver
    sim, law = solver.Simulation(m), configured(m, "pd", rate=1000.0)
    sensors = Sensors(m, law.reads)
    rhs, cpu = [], []
    c0 = time.process_time()
    for t in solver.time_grid(duration, 1000.0)[1:]:
        sim.advance(t, effort=law.update(sim.t, sensors(sim.y)))
        rhs.append(sim.last_call["evaluations"])
        cpu.append(sim.last_call["cpu_s"])
    return {"rhs_mean": float(np.mean(rhs)), "rhs_max": int(np.max(rhs)),
            "kernel_us": 1e6 * float(np.mean(cpu)), "rtf_cpu": duration / (time.process_time() - c0)}


def page_figures(repeat: int, exudyn: str | None, stepping_s: float = 2.0) -> list[dict]:
    """The issue's solver targets, each beside its same-run baseline (Exudyn; the former
    default): stepping RTF by CPU at the default (3-RPR, dt = 1 ms over stepping_s, undamped
    and at damping 0.01), `rpr-flex simulate -m 3rpr` over 5 s and 0.5 s as whole processes
    by CPU time against Exudyn's, and the closed loop's cost per sample. Prints each line."""
    from page_rows import row, tol
    from rpr_flex_ros.model import params
    cli = str(Path(sys.executable).with_name("rpr-flex"))
    script = ROOT / "benchmarks" / "exudyn_3rpr.py"
    exu = {d: child_cpu([exudyn, str(script), "--duration", str(d)], 1) if exudyn else None
           for d in (5.0, 0.5)}
    exu_rtf = f"Exudyn {5.0 / exu[5.0]:.2f} (5 s run)" if exudyn else "Exudyn not installed"
    rows = []
    for zeta, target in ((0.0, ">= 15 (goal 30)"), (0.01, ">= 20")):
        m = params.load("3rpr", {"model.damping_ratio": zeta})
        method, rtol, atol = m.solver.settings(zeta)
        cpu, evals = stepping_cpu(m, stepping_s, repeat)
        former, _ = stepping_cpu(params.load("3rpr", {**FORMER, "model.damping_ratio": zeta}),
                                 stepping_s, repeat)
        rows.append(row(SECTION, f"stepping RTF by CPU, dt = 1 ms over {stepping_s:g} s, damping "
                        f"{zeta:g}, default {method} {tol(rtol)}/{tol(atol)}",
                        f"{stepping_s / cpu:.1f} ({evals / stepping_s:.0f} rhs/s)",
                        f"{exu_rtf}; the former default dop853 1e-6/5e-8 "
                        f"{stepping_s / former:.1f}", target,
                        "benchmarks/bench_solver.py --page-only"))
    for d, target in ((5.0, ">= 10x (goal 20x)"), (0.5, ">= 4x")):
        ours = child_cpu([cli, "simulate", "-m", "3rpr", "--duration", str(d)], repeat)
        ratio = f" -> {exu[d] / ours:.1f}x" if exu[d] else ""
        rows.append(row(SECTION, f"`rpr-flex simulate -m 3rpr --duration {d:g}`, whole process",
                        f"{ours:.2f} s CPU{ratio}",
                        f"Exudyn {exu[d]:.2f} s CPU" if exu[d] else "Exudyn not installed",
                        target, f"benchmarks/exudyn_3rpr.py --duration {d:g} (its own venv)"))
    for zeta in (0.0, 0.01):
        m = params.load("3rpr", {"actuation.mode": "effort", "model.damping_ratio": zeta})
        method, rtol, atol = m.solver.settings(zeta)
        loop = loop_per_sample(m, stepping_s)
        _, evals = stepping_cpu(params.load("3rpr", {"model.damping_ratio": zeta}), 0.2, 1)
        rows.append(row(SECTION, f"closed loop 3-RPR pd at 1 kHz, damping {zeta:g} ({method} "
                        f"{tol(rtol)}/{tol(atol)}): one kernel call per sample",
                        f"{loop['rhs_mean']:.0f} rhs/sample (max {loop['rhs_max']}), "
                        f"{loop['kernel_us']:.0f} us kernel CPU/sample, loop RTF "
                        f"{loop['rtf_cpu']:.1f}",
                        f"prescribed stepping {evals / 200:.0f} rhs/sample", "-",
                        "benchmarks/bench_solver.py --page-only"))
    for r in rows:
        print(f"{r['figure']}: {r['value']} [{r['baseline']}] target {r['target']}", flush=True)
    return rows


def _print_rows(rows: list[dict]) -> None:
    print(f"{'manipulator':<12}{'mode':<17}{'sim s':>6}{'wall s':>9}{'RTF':>8}"
          f"{'RTF cpu':>9}{'overhead us':>13}{'dev. error m':>14}{'evaluations':>13}")
    for r in rows:
        cpu = (f"{r['rtf_cpu']:>9.2f}{r['overhead_us']:>13.1f}" if "rtf_cpu" in r
               else f"{'':>9}{'':>13}")
        print(f"{r['manipulator']:<12}{r['mode']:<17}{r['sim_s']:>6.1f}{r['wall_s']:>9.3f}"
              f"{r['rtf']:>8.2f}{cpu}{r['deviation_error_m']:>14.1e}{r['evaluations']:>13d}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--exudyn", default=os.environ.get("EXUDYN_PYTHON"),
                    help="python interpreter with exudyn installed")
    ap.add_argument("--quick", action="store_true", help="skip the 1 s runs")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    ap.add_argument("--page-only", action="store_true",
                    help="only the performance page's figures (stepping RTF, 5 s / 0.5 s vs "
                         "Exudyn, the closed loop per sample)")
    ap.add_argument("--page-rows", action="store_true",
                    help="end with those figures as page rows (page_rows.py)")
    ap.add_argument("--stepping", action="store_true",
                    help="only the stepping API rows (CPU-time RTF, overhead per interval)")
    args = ap.parse_args()

    if args.page_only:
        rows = page_figures(args.repeat, args.exudyn)
        if args.page_rows:
            from page_rows import emit
            emit(rows)
        return 0
    durations = (0.1,) if args.quick else (0.1, 1.0)
    rows = batch_figures(args.repeat, durations, batch=not args.stepping)
    if args.stepping:
        _print_rows(rows)
        return 0
    cli = [str(Path(sys.executable).with_name("rpr-flex")), "simulate", "--manipulator", "3rpr",
           "--duration", "0.5"]
    ours = whole_process(cli, args.repeat)
    base = exudyn_baseline(args.exudyn, args.repeat)
    startup = startup_figures(args.repeat, rows)
    if args.json:
        print(json.dumps({"runs": rows, "whole_process_s": ours, "baseline": base,
                          "startup": startup},
                         indent=2))
        return 0
    _print_rows(rows)
    print(f"\nwhole process `{' '.join(['rpr-flex'] + cli[1:])}`: {ours:.2f} s (best of "
          f"{args.repeat}); baseline Exudyn 3-RPR 0.5 s: {base['wall_s']:.2f} s [{base['source']}]"
          f" -> {base['wall_s'] / ours:.1f}x faster")
    per_eval = ", ".join(f"{k} {v:.1f} us" for k, v in startup["per_evaluation_us"].items())
    print(f"start-up, whole process: python {startup['python_s']:.3f} s, + numpy "
          f"{startup['numpy_s']:.3f} s, + rpr_flex_ros.model {startup['model_s']:.3f} s; "
          f"C kernel per rhs evaluation (batch 0.1 s): {per_eval}")
    rows = page_figures(args.repeat, args.exudyn)
    if args.page_rows:
        from page_rows import emit
        emit(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
