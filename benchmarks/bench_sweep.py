"""Sweep throughput (simulations per second) on this machine: the same 48-point sweep (1-, 2-,
3-RPR x 2..17 Hz, the paper's 0.1 s window at the study's 10 kHz) on the local pool of N
workers and on a Dask LocalCluster of N single-threaded worker processes on loopback, and,
as the baseline of the same run, the local pool with the former default tolerances
(rtol = atol = 1e-6, before the per-method defaults of issue 8).

    .venv/bin/python benchmarks/bench_sweep.py [--workers 2]

Throughput counts from the first submission to the last result; setup (kernels loaded,
cluster reached) is timed apart;
the tables of the two backends are checked to be identical.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from rpr_flex_ros.sweep import runner, spec
from rpr_flex_ros.sweep.store import read_table

BASELINE_SET = {"solver.rtol": 1e-6, "solver.atol": 1e-6}  # the defaults before issue 8
SPEC = {"name": "bench", "manipulators": ["1rpr", "2rpr", "3rpr"], "duration": 0.1,
        "rate": 10000, "axes": {"trajectory.frequency": {"start": 2, "stop": 17, "step": 1}},
        "metrics": ["max_deviation_mm", "mean_deviation_mm", "first_natural_frequency_Hz"]}


def main() -> None:
    from distributed import LocalCluster
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--page-rows", action="store_true",
                        help="end with the throughputs as performance page rows (page_rows.py)")
    args = parser.parse_args()
    s = spec.from_dict(SPEC, "bench")
    with tempfile.TemporaryDirectory() as tmp:
        local = runner.run(s, Path(tmp) / "pool", workers=args.workers, progress=False)
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          host="127.0.0.1", dashboard_address=None) as cluster:
            dask = runner.run(s, Path(tmp) / "dask", scheduler=cluster.scheduler_address,
                              progress=False)
        same = read_table(Path(tmp) / "pool").equals(read_table(Path(tmp) / "dask"))
        former = runner.run(spec.from_dict({**SPEC, "set": BASELINE_SET}, "bench"),
                            Path(tmp) / "former", workers=args.workers, progress=False)
    former["backend"] += " (former 1e-6/1e-6)"
    for r in (local, dask, former):
        print(f"{r['backend']:<44} {r['computed']} points in {r['seconds']:6.2f} s = "
              f"{r['points_per_s']:6.2f} simulations/s (setup {r['setup_s']:.2f} s)")
    print(f"tables identical: {same}")
    if args.page_rows:
        from page_rows import emit, row
        emit([row("Sweep: 48 points (1-, 2-, 3-RPR x 2..17 Hz, 0.1 s at 10 kHz)",
                  f"simulations/s, {r['backend'].split(' tcp://')[0]}", f"{r['points_per_s']:.2f}",
                  f"{former['points_per_s']:.2f} ({former['backend']})", "",
                  f"benchmarks/bench_sweep.py --workers {args.workers}") for r in (local, dask)])


if __name__ == "__main__":
    main()
