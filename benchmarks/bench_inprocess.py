"""Closed loops through `ros2 launch`: the controller in the simulator's own loop vs lockstep.

Builds this checkout with colcon against the Jazzy tools (as test/jazzy does) and runs
`ros2 launch rpr_flex_ros pipeline.launch.py law:=LAW` unpaced (real_time_factor 0), real
processes on a fresh DDS domain each: the in-process loop (the default: simulator_node runs
the plugin) and, as the baseline, the lockstep loop over topics with controller_node beside
it (loop:=lockstep, what law:= ran before). Each case runs 2 s undamped (undamped links
under a 1 kHz ZOH leave their stroke near 3.5 s) and 5 s at model.damping_ratio 0.01, with
and without the recorder (record:=true), and is repeated: the figure is the median of the
simulator's own real-time factor (sim time / wall time from t = 0 to the last sample, so
start-up is excluded), with the CPU time of every process of the launch (user + system,
start-up included) per second of sim time. Beside them the offline closed loop (no ROS, this
process) as the ceiling. Not a test: numbers depend on the machine and its load.

    .venv/bin/python benchmarks/bench_inprocess.py [--repeats 3] [--laws pd tip]
        [--loops in-process lockstep] [--page-rows]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))  # the test harness and the Jazzy layer
sys.path.insert(0, str(HERE))

import pytest  # noqa: E402  (the Jazzy layer's build helpers skip or fail through it)

from bench_lockstep import offline_loop  # noqa: E402
from jazzy.conftest import _build, _tools_env  # noqa: E402
from jazzy.tools import Jazzy  # noqa: E402
from page_rows import emit, row  # noqa: E402

MANIPULATOR, RATE = "3rpr", 1000.0
# (label, s of sim time, model overrides): the issue's two runs
RUNS = (("2 s undamped", 2.0, []), ("5 s damping 0.01", 5.0, ["model.damping_ratio=0.01"]))
# RTF targets (goal) per loop and law, from issue 18; lockstep: the same for both laws
TARGETS = {("in-process", "pd"): (2.0, 4.0), ("in-process", "tip"): (1.5, None),
           ("lockstep", "pd"): (0.6, None), ("lockstep", "tip"): (0.6, None)}
STOPPED = re.compile(r"stopped at t = \S+ s after (\d+) samples in ([0-9.]+) s wall: "
                     r"real-time factor ([0-9.]+)")
LAUNCH_TIMEOUT = 900.0  # s: a lockstep 5 s run at RTF 0.05 on a loaded machine


def launch_once(install: dict, tmp: Path, law: str, loop: str, duration: float,
                overrides: list[str], record: bool) -> dict:
    """One `ros2 launch ... law:=law loop:=loop`: the simulator's samples, wall s and RTF."""
    params = tmp / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n"
                      f"    manipulator: {MANIPULATOR}\n    publish_rate: {RATE!r}\n"
                      f"    duration: {duration!r}\n    real_time_factor: 0.0\n"
                      + (f"    overrides: {json.dumps(overrides)}\n" if overrides else ""))
    args = ["launch", "rpr_flex_ros", "pipeline.launch.py", f"params_file:={params}",
            f"law:={law}", f"loop:={loop}"]
    if record:
        args += ["record:=true", f"output:={tmp / 'run.mcap'}"]
    tools = Jazzy(install, tmp)
    proc = subprocess.Popen(["ros2", *args], env=tools.env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    out = proc.communicate(timeout=LAUNCH_TIMEOUT)[0]
    match = STOPPED.search(out)
    if proc.returncode != 0 or match is None:
        tail = "\n".join(out.splitlines()[-15:])
        raise RuntimeError(f"ros2 {' '.join(args)} exited {proc.returncode}:\n{tail}")
    return {"samples": int(match.group(1)), "wall_s": float(match.group(2)),
            "rtf": float(match.group(3))}


def children_cpu() -> float:
    """User + system CPU time of this process's waited-for children (and theirs), s."""
    usage = os.times()
    return usage.children_user + usage.children_system


def case(install: dict, law: str, loop: str, label: str, duration: float,
         overrides: list[str], record: bool, repeats: int) -> dict:
    runs = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            before = children_cpu()
            r = launch_once(install, Path(tmp), law, loop, duration, overrides, record)
            r["cpu_s"] = children_cpu() - before  # ros2 launch and every node it waited for
            runs.append(r)
    rtf = statistics.median(r["rtf"] for r in runs)
    cpu = statistics.median(r["cpu_s"] for r in runs) / duration
    return {"law": law, "loop": loop, "run": label, "record": record, "rtf": rtf,
            "rtfs": [r["rtf"] for r in runs], "cpu_per_sim_s": cpu}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs per case (median)")
    ap.add_argument("--laws", nargs="+", default=["pd", "tip"], choices=("pd", "tip"))
    ap.add_argument("--loops", nargs="+", default=["in-process", "lockstep"],
                    choices=("in-process", "lockstep"))
    ap.add_argument("--page-rows", action="store_true",
                    help="end with the runs as performance page rows (page_rows.py)")
    args = ap.parse_args()
    try:
        install = _build(_tools_env(), Path(tempfile.mkdtemp(prefix="bench_colcon_")))
    except (pytest.skip.Exception, pytest.fail.Exception) as exc:
        print(f"bench_inprocess: cannot build with the Jazzy tools: {exc}", file=sys.stderr)
        return 2
    print(f"{MANIPULATOR} at {RATE:g} Hz through `ros2 launch rpr_flex_ros pipeline.launch.py "
          f"law:=LAW loop:=LOOP` unpaced, median of {args.repeats}; {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}")
    print(f"{'loop':>10} {'law':>4} {'run':>17} {'recorder':>8} {'RTF':>7} {'target':>10} "
          f"{'CPU s/sim s':>11}  runs")
    results = []
    for loop in args.loops:
        for law in args.laws:
            for label, duration, overrides in RUNS:
                for record in (False, True):
                    r = case(install, law, loop, label, duration, overrides, record,
                             args.repeats)
                    target, goal = TARGETS[(loop, law)]
                    r["target"], r["goal"] = target, goal
                    results.append(r)
                    want = f">= {target:g}" + (f" ({goal:g})" if goal else "")
                    print(f"{loop:>10} {law:>4} {label:>17} {'yes' if record else 'no':>8} "
                          f"{r['rtf']:7.3f} {want:>10} {r['cpu_per_sim_s']:11.2f}  "
                          + " ".join(f"{x:.3f}" for x in r["rtfs"]), flush=True)
    ceiling = {law: offline_loop(MANIPULATOR, law, 2.0, RATE, [])["rtf"] for law in args.laws}
    print("offline closed loop (no ROS, this process, CPU time): RTF "
          + ", ".join(f"{law} {rtf:.2f}" for law, rtf in ceiling.items()))
    print("RTF: the simulator's sim time / wall time from t = 0 (start-up excluded); CPU: "
          "every process of the launch, start-up included, per second of sim time. "
          "Baseline: the lockstep loop of the same run (what law:= ran before).")
    if args.page_rows:
        base = {(r["law"], r["run"], r["record"]): r for r in results if r["loop"] == "lockstep"}
        rows = []
        for r in results:
            ref = None if r["loop"] == "lockstep" else base.get((r["law"], r["run"],
                                                                  r["record"]))
            command = ("ros2 launch rpr_flex_ros pipeline.launch.py law:=" + r["law"]
                       + (" loop:=lockstep" if r["loop"] == "lockstep" else "")
                       + (" record:=true" if r["record"] else "") + " real_time_factor:=0.0")
            rows.append(row("closed loop through ROS", f"{r['loop']} {r['law']}, {r['run']}"
                            + (", recorded" if r["record"] else ""), f"RTF {r['rtf']:.2f}",
                            f"RTF {ref['rtf']:.2f} lockstep" if ref else "",
                            f">= {r['target']:g}"
                            + (f" (goal {r['goal']:g})" if r["goal"] else ""), command))
        rows += [row("closed loop through ROS", f"offline closed loop {law} (no ROS, CPU time)",
                     f"RTF {rtf:.2f}", command="python benchmarks/bench_lockstep.py")
                 for law, rtf in ceiling.items()]
        emit(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
