"""rpr-flex demo: the paper's study through the real ROS pipeline. For 1-, 2- and 3-RPR it
runs recorder, trajectory and simulator as processes, writes DIR/<name>.mcap, analyses the
bags, checks them against the offline model on the same grid, and writes DIR/report.md."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from .. import output
from ..errors import RprFlexError
from ..nodes.pacing import MAX_REAL_TIME_FACTOR
from ..ros_env import ros_env
from . import examples
from .argtypes import number, path

RATE = 1000.0           # Hz: publish_rate of the pipeline (the nodes' default)
TOLERANCE = 1e-6        # m: bag figures vs the offline model on the same grid
STOP_TIMEOUT = 20.0     # s for a node to finish after SIGINT
DEFAULT_OUTPUT = "out/demo"  # untracked (.gitignore): a demo never rewrites the committed bags/
RUN_TIMEOUT = 120.0     # s for one simulated run of 100 ms (the model compiles once, ~15 s)


def register(sub) -> None:
    """Add the `demo` subcommand to the parser."""
    p = sub.add_parser("demo", help="the study through the ROS pipeline: bags, report, table",
                       **examples("rpr-flex demo --output out/demo"))
    p.add_argument("--output", "-o", type=path, default=DEFAULT_OUTPUT, metavar="DIR",
                   help=f"folder for 1rpr/2rpr/3rpr.mcap, report.md and figures (default "
                        f"{DEFAULT_OUTPUT}, untracked; its bags are replaced; the committed "
                        f"reference bags are in bags/)")
    p.add_argument("--real-time-factor", type=number(0.0, MAX_REAL_TIME_FACTOR), default=1.0,
                   help="simulator pacing (sim s per wall s; 0 = unpaced)")
    p.set_defaults(func=run)


def start(module: str, env: dict, log, *args: str, remaps=(), **params) -> subprocess.Popen:
    """`python -m rpr_flex_ros.nodes.<module> ARGS --ros-args REMAPS -p k:=v ...`."""
    argv = [sys.executable, "-m", f"rpr_flex_ros.nodes.{module}", *args, "--ros-args",
            *remaps]
    for key, value in params.items():
        argv += ["-p", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
    return subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT)


def stop(proc: subprocess.Popen, name: str) -> str:
    """SIGINT (SIGKILL after STOP_TIMEOUT); -> '' or what went wrong."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        code = proc.wait(timeout=STOP_TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return f"{name} did not stop within {STOP_TIMEOUT:.0f} s"
    return f"{name} exited with code {code}" if code != 0 else ""


def record(name: str, bag: Path, window: float, rtf: float, env: dict, log) -> None:
    """One run: the recorder first, then the nodes' launcher (trajectory + simulator); the
    simulator starts t = 0 once the recorder's gate opens (wait_for_subscribers = 1)."""
    recorder = start("start", env, log, "recorder", output=str(bag), manipulator=name,
                     overwrite=True)
    problems = []
    try:
        # no namespace: the run has a ROS domain of its own, and the recorder records the
        # contract's names as they are
        pipeline = start("launcher", env, log, "--manipulator", name, "--namespace", "/",
                         publish_rate=RATE,
                         duration=window, real_time_factor=rtf, wait_for_subscribers=1)
        try:
            code = pipeline.wait(timeout=RUN_TIMEOUT)
        except subprocess.TimeoutExpired:
            problems.append(stop(pipeline, f"{name}: pipeline") or
                            f"{name}: pipeline did not finish in {RUN_TIMEOUT:.0f} s")
        else:
            if code != 0:
                problems.append(f"{name}: pipeline exited with code {code}")
        time.sleep(0.5)  # the last samples reach the recorder (reliable QoS)
    finally:
        problems.append(stop(recorder, f"{name}: recorder_node"))  # finishes the bag
    problems = [p for p in problems if p]
    if problems:
        raise RprFlexError("; ".join(problems) + f" (see {log.name})")


def run(args) -> int:
    """Record the three manipulators through the pipeline, analyse, report, check."""
    from ..study import analysis
    from ..study import paper
    from ..study.report import table
    from ..model import params
    from ..model.solver import simulate
    from .analyze import report

    out = Path(args.output)
    env = ros_env()
    start = time.monotonic()
    bags, offline = [], {}
    with output.open_log(Path("log", "demo.log"), out) as log:
        for k, name in enumerate(params.MANIPULATORS, 1):
            m = params.load(name)
            window = m.study.window
            bag = out / f"{name}.mcap"
            # The offline run on the same grid: the figures the bag must reproduce.
            print(f"[{k}/3] {name}: offline model on the {RATE:.0f} Hz grid; recording "
                  f"{window * 1e3:.0f} ms of the pipeline (recorder, trajectory, simulator) "
                  f"to {bag} ...", file=sys.stderr, flush=True)
            offline[name] = paper.result_metrics(simulate(m, window, rate=RATE), window)
            t0 = time.monotonic()
            record(name, bag, window, args.real_time_factor, env, log)
            print(f"      recorded in {time.monotonic() - t0:.1f} s ({bag.stat().st_size} "
                  f"bytes)", file=sys.stderr, flush=True)
            bags.append(bag)
    print("analysing the bags, `rpr-flex compare` on its 10 kHz grid, writing the report ...",
          file=sys.stderr, flush=True)
    runs, results = analysis.analyze(bags)
    compare = paper.run()
    report(runs, results, out / "report.md", out,
           title="rpr_flex_ros demo: the paper's study through the ROS pipeline",
           intro="Each row is one MCAP bag recorded by `recorder_node` while `simulator_node` "
                 "and `trajectory_node` ran the 30 mm / 10 Hz circle of Eq 22 "
                 f"(`rpr-flex demo --output {args.output}`). The bags carry the "
                 f"{RATE:.0f} Hz samples; the offline columns are the model on the same grid, "
                 "equal to the bags to the last digits. `rpr-flex compare` evaluates a 10 kHz "
                 "grid (last column): a peak falls between two 1 kHz samples, so the 1 kHz "
                 "maxima read a few to ~15 micrometres lower. The paper's figures are beside "
                 "them; the closure residual is not on the topics.",
           offline=offline, compare=compare)
    print(table(results, offline, compare))
    wall = time.monotonic() - start
    print(f"wall time {wall:.1f} s; report: {out / 'report.md'}", file=sys.stderr)
    bad = [(n, r) for n, r in results.items() if r["samples_missing"]
           or max(abs(r[q] - offline[n][q]) for q in ("max_deviation_mm", "mean_deviation_mm"))
           * 1e-3 > TOLERANCE]
    if bad:
        raise RprFlexError("bag figures differ from the offline model by more than "
                           f"{TOLERANCE:g} m or miss samples: {', '.join(n for n, _ in bad)}")
    return 0
