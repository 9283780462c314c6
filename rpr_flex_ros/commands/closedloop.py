"""rpr-flex closedloop: the closed-loop study through the real ROS nodes.

For each manipulator and control law it records one MCAP bag of recorder_node while
simulator_node runs the law in its own loop (parameter controller; --loop lockstep:
controller_node drives it, actuation effort, sync lockstep) and trajectory_node publishes
the reference with its stop-and-hold (trajectory.stop_time), then figures every bag over the
paper's window and over the whole run (residual vibration after the stop), checks them
against the offline closed loop (control.loop, which both loops reproduce bit for bit), and
writes DIR/report.md, DIR/results.json and the figures beside the bags.

A sibling of `demo`, not a part of it: its runs need a controller instead of the prescribed
drive, its figures (efforts per actuated joint, residual vibration) are not the paper's
columns, and it takes its own windows; both share demo's process handling.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from .. import output
from ..control import LOOPS
from ..errors import RprFlexError
from ..nodes.launcher import namespace_args
from ..ros_env import ros_env
from . import examples
from .argtypes import number, path
from .demo import RUN_TIMEOUT, start, stop

RATE = 1000.0          # Hz: control rate = publish rate (one command per sample)
DURATION = 0.5         # s: the long window
STOP_TIME = 0.2        # s: two revolutions of the 10 Hz circle, then the stop ...
STOP_DURATION = 0.05   # s: ... half a period of deceleration; at rest from 0.25 s
MANIPULATORS = ("1rpr", "2rpr", "3rpr", "3rpr_prismatic")
LAWS = ("pd", "tip")
# m (and N, N m): bag figures vs the offline closed loop. Both loops are bit-identical to it,
# so only the order of summation differs (figures of the same float64 samples).
TOLERANCE = 1e-9
DEFAULT_OUTPUT = "out/closedloop"  # untracked; the committed study is bags/closedloop
# Recorded: what the analysis reads, and the commands (no markers, modal states, clock,
# preview: a 0.5 s bag stays ~0.2 MB)
TOPICS = ("rpr/platform_pose", "rpr/reference_pose", "rpr/tip_deflection",
          "rpr/joint_states", "rpr/effort_command")
SETTLE = 1.0           # s after the simulator's end for the last references to be recorded


def register(sub) -> None:
    """Add the `closedloop` subcommand to the parser."""
    p = sub.add_parser("closedloop", help="the closed-loop study through the ROS nodes: "
                       "bags, report, table",
                       **examples("rpr-flex closedloop --manipulators 1rpr --laws pd "
                                  "--duration 0.03 --stop-time 0.01 --stop-duration 0.01 "
                                  "--output out/closedloop_short"))
    p.add_argument("--output", "-o", type=path, default=DEFAULT_OUTPUT, metavar="DIR",
                   help=f"folder for the bags, report.md, results.json and figures (default "
                        f"{DEFAULT_OUTPUT}; the committed study is bags/closedloop)")
    p.add_argument("--manipulators", nargs="+", choices=MANIPULATORS, default=list(MANIPULATORS))
    p.add_argument("--laws", nargs="+", choices=LAWS, default=list(LAWS))
    p.add_argument("--loop", choices=LOOPS, default=LOOPS[0],
                   help=f"{LOOPS[0]} = simulator_node runs the law in its own loop (default); "
                        "lockstep = controller_node runs it, over topics")
    p.add_argument("--duration", type=number(0.0, 60.0, lo_open=True, unit="s"),
                   default=DURATION, help=f"s of each run (default {DURATION:g})")
    p.add_argument("--stop-time", type=number(0.0, unit="s"), default=STOP_TIME,
                   help=f"trajectory.stop_time, s (default {STOP_TIME:g})")
    p.add_argument("--stop-duration", type=number(0.0, lo_open=True, unit="s"),
                   default=STOP_DURATION, help=f"trajectory.stop_duration, s (default "
                                               f"{STOP_DURATION:g})")
    p.set_defaults(func=run)


def overrides(args) -> list[str]:
    """The stop-and-hold overrides of the run (trajectory.stop_time, stop_duration)."""
    return [f"trajectory.stop_time={args.stop_time!r}",
            f"trajectory.stop_duration={args.stop_duration!r}"]


def _ros_list(values) -> str:
    return "[" + ",".join(f"'{v}'" for v in values) + "]"


def record(name: str, law: str, bag: Path, duration: float, extra: list[str], env: dict,
           log, loop: str = LOOPS[0]) -> None:
    """One run: recorder and trajectory nodes (and, loop lockstep, controller_node), then the
    simulator (running law itself, or effort in lockstep), which starts t = 0 once the
    recorder's gate is open (and a controller is there); the others are stopped once the
    simulator has published t = duration. The run
    has a namespace of its own (the bag names its topics without it): on a ROS domain that
    other pipelines share (a user's ROS_DOMAIN_ID), no command reaches another loop."""
    remaps = namespace_args(f"/closedloop_{os.getpid()}")
    common = {"manipulator": name, "publish_rate": RATE, "overrides": _ros_list(extra),
              "remaps": remaps}
    # the recorder records the manipulator as the simulator runs it (effort mode)
    recorder = start("start", env, log, "recorder", output=str(bag), overwrite=True,
                     topics=_ros_list(TOPICS), sync=loop, law=law,
                     **{**common, "overrides": _ros_list(extra + ["actuation.mode=effort"])})
    procs = [("trajectory_node", start("start", env, log, "trajectory", wait_for_subscribers=1,
                                       **common))]
    if loop == "lockstep":
        procs.append(("controller_node", start("start", env, log, "controller", law=law,
                                               **common)))
        drive = {"actuation": "effort", "sync": "lockstep"}
    else:
        drive = {"controller": law}
    problems = []
    try:
        sim = start("start", env, log, "simulator", duration=duration, real_time_factor=0.0,
                    wait_for_subscribers=1, **drive, **common)
        procs.append(("simulator_node", sim))
        try:
            sim.wait(timeout=RUN_TIMEOUT + 200 * duration)  # its code: stop() below
            time.sleep(SETTLE)  # the trajectory node's last references reach the recorder
        except subprocess.TimeoutExpired:
            problems.append(f"{name} {law}: simulator_node did not finish in time")
    finally:
        for node, proc in procs[::-1]:
            problems.append(stop(proc, f"{name} {law}: {node}"))
        problems.append(stop(recorder, f"{name} {law}: recorder_node"))  # finishes the bag
    problems = [p for p in problems if p]
    if problems:
        raise RprFlexError("; ".join(problems) + f" (see {log.name})")


def manipulator(name: str, extra: list[str]):
    """The manipulator a closed loop runs: `name` with the overrides, in effort mode."""
    from ..model import params
    from ..schema import parse_override
    return params.load(name, dict(parse_override(o) for o in
                                  extra + ["actuation.mode=effort"]))


def offline(name: str, law: str, duration: float, extra: list[str]):
    """The offline closed loop on the same grid (control.loop): the run the bag must be."""
    from ..control.loop import closed_loop
    m = manipulator(name, extra)
    return m, closed_loop(m, law, duration, RATE)


def offline_figures(m, res, window: float | None) -> dict:
    """closed_loop_metrics of an offline Result, as the bag analysis computes them."""
    from ..study.metrics import closed_loop_metrics
    tr = m.trajectory
    rest = None if tr.stop_time is None else tr.stop_time + tr.stop_duration
    efforts = {j: res.effort[:, k] for k, j in enumerate(m.actuated)}
    return closed_loop_metrics(res.t, res.deviation, res.tip_deflection, efforts,
                               float(res.t[-1]) if window is None else window, rest)


def largest_difference(a: dict, b: dict) -> float:
    """max |a - b| over the numbers of two figure dicts (nested peak_effort included)."""
    diffs = [0.0]
    for key, value in a.items():
        if isinstance(value, dict):
            diffs.append(largest_difference(value, b[key]))
        elif isinstance(value, list):
            diffs += [abs(x - y) for x, y in zip(value, b[key])]
        elif isinstance(value, float):
            scale = 1e-3 if key.endswith("_mm") else 1.0  # mm figures compared in m
            diffs.append(abs(value - b[key]) * scale)
    return max(diffs)


def run(args) -> int:
    """Record every case through the nodes, check it against the offline loop, report."""
    from ..study import analysis
    from ..study.report import closed_loop_markdown, closed_loop_table
    from ..model import params

    if args.stop_time >= args.duration:  # before anything is written
        raise RprFlexError(f"--stop-time {args.stop_time:g} s: must be before the end of the "
                           f"run (--duration {args.duration:g} s)")
    extra = overrides(args)
    for name in args.manipulators:  # every parameter checked before anything is made
        manipulator(name, extra)
    out = Path(args.output)
    paper = params.Study().window
    env = ros_env()
    begin = time.monotonic()
    rows, runs, problems = [], [], []
    cases = [(n, law) for n in args.manipulators for law in args.laws]
    with output.open_log(Path("log", "closedloop.log"), out) as log:
        for k, (name, law) in enumerate(cases, 1):
            bag = out / f"{name}_{law}.mcap"
            print(f"[{k}/{len(cases)}] {name} law {law}: offline closed loop, then "
                  f"{args.duration * 1e3:.0f} ms through the nodes ({args.loop}) to {bag} ...",
                  file=sys.stderr, flush=True)
            m, res = offline(name, law, args.duration, extra)
            t0 = time.monotonic()
            record(name, law, bag, args.duration, extra, env, log, args.loop)
            (run,) = analysis.load(bag)
            windows = {"paper": min(paper, args.duration), "whole": None}
            row = {"manipulator": name, "law": law, "bag": bag.name,
                   "actuation": run.actuation(), "samples_missing": run.missing}
            row.update({label: run.closed_loop(w) for label, w in windows.items()})
            row["largest_bag_minus_offline"] = max(
                largest_difference(row[label], offline_figures(m, res, w))
                for label, w in windows.items())
            if run.missing or row["largest_bag_minus_offline"] > TOLERANCE:
                problems.append(f"{name} {law}")
            print(f"      recorded in {time.monotonic() - t0:.1f} s ({bag.stat().st_size} "
                  f"bytes); bag - offline {row['largest_bag_minus_offline']:.1e}",
                  file=sys.stderr, flush=True)
            rows.append(row)
            runs.append(run)
    settings = {"loop": args.loop, "rate_hz": RATE, "duration_s": args.duration,
                "stop_time_s": args.stop_time,
                "stop_duration_s": args.stop_duration, "paper_window_s": paper,
                "tolerance": TOLERANCE,
                "largest_bag_minus_offline": max(r["largest_bag_minus_offline"] for r in rows)}
    output.write_text(out / "results.json", json.dumps({"settings": settings, "runs": rows},
                                                       indent=2))
    figs = closed_loop_figures(runs, out, args.stop_time + args.stop_duration)
    command = " ".join(["rpr-flex closedloop", *sys.argv[2:]]) \
        if sys.argv[1:2] == ["closedloop"] else "rpr-flex closedloop"
    output.write_text(out / "report.md", closed_loop_markdown(rows, settings, figs, command))
    print(closed_loop_table(rows))
    print(f"wall time {time.monotonic() - begin:.1f} s; report: {out / 'report.md'}",
          file=sys.stderr)
    if problems:
        raise RprFlexError(f"bag figures differ from the offline closed loop by more than "
                           f"{TOLERANCE:g} or miss samples: {', '.join(problems)}")
    return 0


def closed_loop_figures(runs, folder: Path, rest: float) -> dict[str, str]:
    """Deviation and tip deflection of link 1 against time, one panel per law, one colour
    per manipulator (plots.colour); the reference is at rest from `rest` (dotted)."""
    from ..study import plots
    out = {}
    laws = list(dict.fromkeys(r.control.get("law", "") for r in runs))
    series = {"closedloop_deviation": ("|P - P_des| (mm)", lambda r: r.deviation),
              "closedloop_tip1": ("w_1(l) (mm)", lambda r: r.tip[:, 0])}
    for name, (ylabel, get) in series.items():
        panels = [(f"law {law}", [(r.label, r.t, get(r), _colour(r)) for r in runs
                                  if r.control.get("law") == law]) for law in laws]
        out[name] = f"{name}.png"
        plots.panels_figure(panels, ylabel, str(folder / out[name]), 1e3, mark=rest,
                            log=name == "closedloop_deviation")
    return out


def _colour(run) -> str:
    """The manipulator's colour (plots.colour); the prismatic 3-RPR one of its own."""
    from ..study import plots
    return "C3" if run.key == "3rpr_prismatic" else plots.colour(run.label)
