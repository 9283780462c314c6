"""Topic throughput of the pipeline: real-time factor reached, messages lost, CPU per sample.

For each requested real_time_factor (0 = as fast as possible) runs recorder_node,
trajectory_node and simulator_node (every topic recorded, /diagnostics too) on a fresh DDS
domain, and counts, per recorded topic, how many of the published samples the bag holds.
Reports the achieved factor of each run (the simulator's wall figure from t = 0 to its last
sample, and the median of its /diagnostics statuses), the highest paced factor with no loss,
and the unpaced factor. Not a test: numbers depend on the machine.

Beside the wall-clock factor, each process's CPU time (user + system, from /proc, between
the simulator's t = 0 and its last sample: start-up excluded) per second of sim time, split
by thread: the main thread (the simulator's loop; the others' wait for their stop flag),
DDS's own threads (dds.*: receive, events) and the rest (the executor's callbacks). On a
machine shared with other work the wall figure follows the load, the CPU figures hardly do.
The simulator's CPU per sample is split into the model's step (its integrator CPU, from
/diagnostics' cpu_time_per_step_s, which the kernel sets) and the rest, ROS's cost
(publishing, pacing, waiting), which stays meaningful when the kernel gets cheaper.
"CPU-bound RTF" is what the three processes allow on 2 free cores: sim time / max(the
busiest process, half the total).

    .venv/bin/python benchmarks/bench_topics.py [--manipulator 3rpr] [--duration 5]
        [--modes 1] [--overrides model.modes=0] [--factors 0.5 1 1.5 2 3 0]

The nodes are those of the venv whose python runs the script: run it with another
checkout's .venv/bin/python for that checkout's figures (the before of a change).
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # the test harness

from rpr_flex_ros import topics  # noqa: E402
from rpr_flex_ros.bag.reader import Bag  # noqa: E402
from integration.harness import Launcher, assert_clean_exit  # noqa: E402

PER_SAMPLE = (topics.CLOCK, topics.JOINT_STATES, topics.MODAL_STATES, topics.TIP_DEFLECTION,
              topics.PLATFORM_POSE, topics.REFERENCE_POSE)
UNPACED_TARGET, UNPACED_GOAL = 1.0, 2.0  # issue 18: unpaced 3-RPR pipeline RTF, 2 cores
PACED_TARGET = 0.99  # issue 18: achieved RTF on /diagnostics at real_time_factor 1
MARKER_EVERY = 20  # default marker_rate 50 Hz at 1 kHz
CORES = 2  # the machine the figures are for
TICK = os.sysconf("SC_CLK_TCK")
GROUPS = ("main", "dds", "rest")
RUN_TIMEOUT = 600.0  # s for one run on a loaded machine


def thread_cpu(pid: int) -> dict[str, float]:
    """CPU time (user + system, s) of a live process so far, by thread group: main (the
    thread of pid), dds (Fast DDS's threads, named dds.*), rest."""
    out = dict.fromkeys(GROUPS, 0.0)
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
            name = (task / "comm").read_text().strip()
        except OSError:  # the thread ended meanwhile
            continue
        group = ("main" if task.name == str(pid) else "dds" if name.startswith("dds.")
                 else "rest")
        out[group] += (int(fields[11]) + int(fields[12])) / TICK
    return out


def diagnosed(bag: Bag, rate: float) -> tuple[float, float]:
    """From the simulator's /diagnostics statuses: (median real_time_factor while playing,
    the first and last windows left out: they hold the start and the end; the model step's
    mean CPU time per sample, s, each window weighted by its samples)."""
    rtf, steps, cpu, t_before = [], 0, 0.0, 0.0
    for _raw, msg in bag.decoded([topics.DIAGNOSTICS.name]):
        pairs = {kv.key: kv.value for kv in msg.status[0].values}
        if pairs.get("state") != "playing":
            continue
        t = float(pairs["sim_time_s"])
        n, t_before = round((t - t_before) * rate), t
        if pairs["cpu_time_per_step_s"] != "n/a" and n > 0:
            steps, cpu = steps + n, cpu + n * float(pairs["cpu_time_per_step_s"])
        if pairs["real_time_factor"] != "n/a":
            rtf.append(float(pairs["real_time_factor"]))
    inner = rtf[1:-1] or rtf
    return (statistics.median(inner) if inner else float("nan"),
            cpu / steps if steps else float("nan"))


def run_once(manipulator: str, modes: int, overrides: list[str], duration: float,
             factor: float, rate: float, tmp: Path) -> dict:
    samples = round(duration * rate) + 1
    expect = {t.name: samples for t in PER_SAMPLE}
    expect[topics.MARKERS.name] = (samples - 1) // MARKER_EVERY + 1
    launcher = Launcher(tmp / "log")
    bag_path = tmp / "bench.mcap"
    model = {**({"modes": modes} if modes else {}),  # modes:=0 is rigid
             **({"overrides": overrides} if overrides else {})}
    try:
        rec = launcher.start("recorder_node", output=str(bag_path), manipulator=manipulator,
                             topics=[t.relative for t in topics.ALL]
                             + [topics.PARAMETER_EVENTS.name, topics.DIAGNOSTICS.name])
        traj = launcher.start("trajectory_node", manipulator=manipulator, publish_rate=rate,
                              **model)
        sim = launcher.start("simulator_node", manipulator=manipulator, duration=duration,
                             real_time_factor=factor, publish_rate=rate, wait_for_subscribers=1,
                             **model)
        procs = {"simulator": sim, "trajectory": traj, "recorder": rec}
        sim.wait_for_line("publishing from t = 0", RUN_TIMEOUT)
        start = {name: thread_cpu(p.popen.pid) for name, p in procs.items()}
        sim.wait_for_line("stopped at t = ", RUN_TIMEOUT)
        end = {name: thread_cpu(p.popen.pid) for name, p in procs.items()}
        assert_clean_exit(sim, timeout=RUN_TIMEOUT)
        for proc in (traj, rec):
            proc.signal()
            assert_clean_exit(proc, timeout=RUN_TIMEOUT)
    finally:
        launcher.close()
    with Bag(bag_path) as bag:
        counts = bag.counts
        diagnosed_rtf, step_cpu = diagnosed(bag, rate)
    achieved = float(re.search(r"wall: real-time factor ([0-9.]+)", sim.stderr).group(1))
    lost = {name: count - counts.get(name, 0) for name, count in expect.items()}
    cpu = {name: {g: end[name][g] - start[name][g] for g in GROUPS} for name in procs}
    total = {name: sum(c.values()) for name, c in cpu.items()}
    bound = duration / max(max(total.values()), sum(total.values()) / CORES)
    steps = samples - 1
    return {"factor": factor, "achieved": achieved, "diagnosed": diagnosed_rtf, "lost": lost,
            "sent": sum(expect.values()), "cpu": cpu, "total": total,
            "cpu_bound_rtf": bound,
            "step_ms": 1e3 * step_cpu, "ros_ms": 1e3 * (total["simulator"] / steps - step_cpu)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manipulator", default="3rpr")
    ap.add_argument("--modes", type=int, default=0, help="modes per link (0 = file's, 3); "
                    "1 makes the model fast enough to find where the pipeline loses")
    ap.add_argument("--overrides", nargs="+", default=[], metavar="KEY=VALUE",
                    help="overrides of the simulator and trajectory nodes, e.g. "
                         "model.modes=0 (rigid links: a nearly free model, the pipeline's "
                         "own ceiling)")
    ap.add_argument("--duration", type=float, default=5.0, help="s of sim time per run")
    ap.add_argument("--rate", type=float, default=1000.0, help="publish_rate, Hz")
    ap.add_argument("--factors", type=float, nargs="+", default=[1.0, 0.0])
    ap.add_argument("--page-rows", action="store_true",
                    help="end with the unpaced run as performance page rows (page_rows.py)")
    args = ap.parse_args()
    rows = []
    print(f"{args.manipulator} (modes {args.modes or 'of the file'}"
          + (f", overrides {' '.join(args.overrides)}" if args.overrides else "")
          + f"), {args.duration:g} s sim time at {args.rate:g} Hz: simulator + trajectory + "
          f"recorder, every topic recorded; {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f}")
    print(f"{'asked':>6} {'achieved':>9} {'diag':>6} {'msgs':>7} {'lost':>5}  CPU s per sim s: "
          "simulator (main/dds/rest), trajectory, recorder | sim ms/sample: step, ROS | "
          "CPU-bound RTF")
    for factor in args.factors:
        with tempfile.TemporaryDirectory() as tmp:
            r = run_once(args.manipulator, args.modes, args.overrides, args.duration, factor,
                         args.rate, Path(tmp))
        rows.append(r)
        per = ", ".join(f"{k}={v}" for k, v in r["lost"].items() if v)
        c, t, d = r["cpu"], r["total"], args.duration
        split = "/".join(f"{c['simulator'][g] / d:.2f}" for g in GROUPS)
        print(f"{factor:6.2f} {r['achieved']:9.3f} {r['diagnosed']:6.3f} {r['sent']:7d} "
              f"{sum(r['lost'].values()):5d}  {t['simulator'] / d:5.2f} ({split}) "
              f"{t['trajectory'] / d:5.2f} {t['recorder'] / d:5.2f} | {r['step_ms']:6.3f} "
              f"{r['ros_ms']:6.3f} | {r['cpu_bound_rtf']:6.3f}  {per or ''}", flush=True)
        for name in ("trajectory", "recorder"):
            print(f"{'':>37}{name} main/dds/rest: "
                  + "/".join(f"{c[name][g] / d:.2f}" for g in GROUPS))
    clean = [r for r in rows if r["factor"] > 0 and not any(r["lost"].values())]
    if clean:
        best = max(clean, key=lambda r: r["achieved"])
        print(f"highest loss-free paced run: asked {best['factor']:g}, achieved "
              f"{best['achieved']:.3f} (wall), {best['diagnosed']:.3f} (/diagnostics)")
    for r in rows:
        if r["factor"] == 1.0:
            print(f"paced at 1.0: /diagnostics real-time factor {r['diagnosed']:.3f} "
                  f"(target >= {PACED_TARGET:g}), {sum(r['lost'].values())} lost")
        if r["factor"] == 0:
            print(f"unpaced: real-time factor {r['achieved']:.3f}, "
                  f"{sum(r['lost'].values())} of {r['sent']} messages lost, CPU-bound "
                  f"{r['cpu_bound_rtf']:.3f} (issue 18: target >= {UNPACED_TARGET:g}, goal "
                  f"{UNPACED_GOAL:g}; simulator CPU per sample: model step "
                  f"{r['step_ms']:.3f} ms, ROS {r['ros_ms']:.3f} ms)")
    if args.page_rows:
        from page_rows import emit, row
        emit([row("Pipeline: trajectory_node + simulator_node + recorder_node, unpaced",
                  f"{args.manipulator} real-time factor (wall), {args.duration:g} s at "
                  f"{args.rate:g} Hz", f"{r['achieved']:.2f}, {sum(r['lost'].values())} of "
                  f"{r['sent']} messages lost", f"CPU-bound {r['cpu_bound_rtf']:.2f}",
                  f">= {UNPACED_TARGET:g}", "benchmarks/bench_topics.py --manipulator "
                  f"{args.manipulator} --duration {args.duration:g} --factors 0")
              for r in rows if r["factor"] == 0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
