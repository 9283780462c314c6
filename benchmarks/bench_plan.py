"""What live trajectory changes cost a controller (issue 17, class 1): Plan.reference per
block of samples against the number of past changes, and one reachability check of a long
change list, CPU time (time.process_time) and peak memory of this process.

    python benchmarks/bench_plan.py [--manipulator 3rpr] [--changes 0 10 100 1000]

Before (main d35a84c): Plan.reference 0.01 ms with 0 changes, 17 ms with 100, 156 ms with
1000 (per call at one time); a 1000-change list of 10 s blends at 100 Hz ~300 s to check.
"""
from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from rpr_flex_ros.control.reference import BLOCK
from rpr_flex_ros.model import params
from rpr_flex_ros.model.trajectory import Plan

REPEATS = 20  # calls timed per figure


def plan_with(m, count: int, blend: float, frequency: float) -> Plan:
    """count changes from t = 1 s, each a blend of `blend` s alternating the frequency."""
    plan = Plan(m)
    for k in range(count):
        plan = plan.changed(1.0 + k, blend, frequency=frequency if k % 2 else
                            m.trajectory.frequency)
    return plan


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--manipulator", default="3rpr")
    p.add_argument("--changes", type=int, nargs="+", default=[0, 10, 100, 1000])
    args = p.parse_args()
    m = params.load(args.manipulator)
    print(f"{m.name}: Plan.reference of one block of {BLOCK} samples after the last change "
          "(CPU ms per call)")
    for count in args.changes:
        plan = plan_with(m, count, 0.05, 5.0)
        t = plan.settled + 1.0 + np.arange(BLOCK) / 1000.0
        plan.reference(t)  # warm
        start = time.process_time()
        for _ in range(REPEATS):
            plan.reference(t)
        print(f"  {count:5d} changes: {(time.process_time() - start) / REPEATS * 1e3:8.3f} ms")
    plan = plan_with(m, max(args.changes), 10.0, 100.0)
    start = time.process_time()
    plan.check_reachable()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"check_reachable of {len(plan.changes)} changes (10 s blends, 100 Hz): "
          f"{time.process_time() - start:.2f} s CPU, peak RSS {peak:.0f} MB")


if __name__ == "__main__":
    main()
