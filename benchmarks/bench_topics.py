"""Topic throughput of the pipeline: real-time factor reached and messages lost per factor.

For each requested real_time_factor (0 = as fast as possible) runs trajectory_node,
simulator_node and a raw-counting subscriber in a third process (test/integration/probe.py,
reliable QoS) on a fresh DDS domain, and counts, per simulator topic, how many of the
published samples arrived. Reports the achieved factor of each run, the highest paced
factor with no loss, and the unpaced factor. Not a test: numbers depend on the machine.

Beside the wall-clock factor, each process's CPU time (user + system, all its threads, from
wait4) per second of sim time: on a machine shared with other work the wall figure follows
the load, the CPU figures hardly do. "CPU-bound RTF" is what they allow on 2 free cores:
sim time / max(the busiest process, half the total). With a nearly free model (e.g.
`--overrides model.modes=0`, rigid links) it is the pipeline's own ceiling.

    .venv/bin/python benchmarks/bench_topics.py [--manipulator 1rpr] [--duration 3]
        [--modes 1] [--overrides model.modes=0] [--factors 0.5 1 1.5 2 3 0]
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # the test harness

from rpr_flex_ros import topics  # noqa: E402
from integration.harness import Launcher, assert_clean_exit, read_probe  # noqa: E402

STATE = (topics.CLOCK, topics.JOINT_STATES, topics.MODAL_STATES, topics.TIP_DEFLECTION,
         topics.PLATFORM_POSE)
UNPACED_TARGET = 2.0  # issue 8: unpaced 3-RPR pipeline RTF on 2 cores (goal 4)
MARKER_EVERY = 20  # default marker_rate 50 Hz at 1 kHz
CORES = 2  # the machine the figures are for


def reap(proc, timeout: float) -> float:
    """Wait for proc's exit (its exit code set for assert_clean_exit); its CPU time, s."""
    deadline = time.monotonic() + timeout
    while True:
        pid, status, usage = os.wait4(proc.popen.pid, os.WNOHANG)
        if pid:
            proc.popen.returncode = os.waitstatus_to_exitcode(status)
            return usage.ru_utime + usage.ru_stime
        if time.monotonic() > deadline:
            return float("nan")  # assert_clean_exit reports the process still running
        time.sleep(0.05)


def run_once(manipulator: str, modes: int, overrides: list[str], duration: float,
             factor: float, rate: float, tmp: Path) -> dict:
    samples = round(duration * rate) + 1
    expect = {t.name: samples for t in STATE}
    expect[topics.MARKERS.name] = (samples - 1) // MARKER_EVERY + 1
    launcher = Launcher(tmp / "log")
    out = tmp / "probe.pkl"
    try:
        traj = launcher.start("trajectory_node", manipulator=manipulator, publish_rate=rate)
        probe = launcher.start("probe", str(out), *(f"{k}=0" for k in expect))
        sim = launcher.start("simulator_node", manipulator=manipulator, duration=duration,
                             real_time_factor=factor, publish_rate=rate, wait_for_subscribers=1,
                             **({"modes": modes} if modes else {}),  # modes:=0 is rigid
                             **({"overrides": overrides} if overrides else {}))
        cpu = {"simulator": reap(sim, 600)}
        assert_clean_exit(sim)
        probe.signal()
        cpu["subscriber"] = reap(probe, 60)
        assert_clean_exit(probe)
        traj.signal()
        cpu["trajectory"] = reap(traj, 60)
        assert_clean_exit(traj)
    finally:
        launcher.close()
    got, _ = read_probe(out)
    achieved = float(re.search(r"wall: real-time factor ([0-9.]+)", sim.stderr).group(1))
    lost = {name: count - len(got[name]) for name, count in expect.items()}
    per_s = {name: c / duration for name, c in cpu.items()}
    bound = duration / max(max(cpu.values()), sum(cpu.values()) / CORES)
    return {"factor": factor, "achieved": achieved, "lost": lost,
            "sent": sum(expect.values()), "cpu_per_s": per_s, "cpu_bound_rtf": bound}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manipulator", default="1rpr")
    ap.add_argument("--modes", type=int, default=0, help="modes per link (0 = file's, 3); "
                    "1 makes the model fast enough to find where the subscriber loses")
    ap.add_argument("--overrides", nargs="+", default=[], metavar="KEY=VALUE",
                    help="the simulator's overrides parameter, e.g. model.modes=0 (rigid "
                         "links: a nearly free model, the pipeline's own ceiling)")
    ap.add_argument("--duration", type=float, default=3.0, help="s of sim time per run")
    ap.add_argument("--rate", type=float, default=1000.0, help="publish_rate, Hz")
    ap.add_argument("--factors", type=float, nargs="+", default=[0.5, 1.0, 1.5, 2.0, 3.0, 0.0])
    ap.add_argument("--page-rows", action="store_true",
                    help="end with the unpaced run as performance page rows (page_rows.py)")
    args = ap.parse_args()
    rows = []
    print(f"{args.manipulator} (modes {args.modes or 'of the file'}"
          + (f", overrides {' '.join(args.overrides)}" if args.overrides else "")
          + f"), {args.duration:g} s sim time at {args.rate:g} Hz, subscriber in another "
          "process, reliable QoS")
    print(f"{'asked':>6} {'achieved':>9} {'msgs':>7} {'lost':>6}  CPU s per sim s (simulator, "
          f"trajectory, subscriber)  CPU-bound RTF  lost per topic")
    for factor in args.factors:
        with tempfile.TemporaryDirectory() as tmp:
            r = run_once(args.manipulator, args.modes, args.overrides, args.duration, factor,
                         args.rate, Path(tmp))
        rows.append(r)
        per = ", ".join(f"{k}={v}" for k, v in r["lost"].items() if v)
        c = r["cpu_per_s"]
        print(f"{factor:6.2f} {r['achieved']:9.3f} {r['sent']:7d} {sum(r['lost'].values()):6d}"
              f"  {c['simulator']:5.2f} {c['trajectory']:5.2f} {c['subscriber']:5.2f}"
              f"{r['cpu_bound_rtf']:28.3f}  {per or '-'}", flush=True)
    clean = [r for r in rows if r["factor"] > 0 and not any(r["lost"].values())]
    if clean:
        best = max(clean, key=lambda r: r["achieved"])
        print(f"highest loss-free paced run: asked {best['factor']:g}, achieved "
              f"{best['achieved']:.3f}")
    for r in rows:
        if r["factor"] == 0:
            print(f"unpaced: real-time factor {r['achieved']:.3f}, "
                  f"{sum(r['lost'].values())} of {r['sent']} messages lost, CPU-bound "
                  f"{r['cpu_bound_rtf']:.3f} "
                  f"(issue 8: target >= {UNPACED_TARGET:g}, before 1.0-1.26 for the 3-RPR)")
    if args.page_rows:
        from page_rows import emit, row
        emit([row("Pipeline: trajectory_node + simulator_node + a subscriber process, unpaced",
                  f"{args.manipulator} real-time factor (wall), {args.duration:g} s at "
                  f"{args.rate:g} Hz", f"{r['achieved']:.2f}, {sum(r['lost'].values())} of "
                  f"{r['sent']} messages lost", f"CPU-bound {r['cpu_bound_rtf']:.2f}",
                  f">= {UNPACED_TARGET:g}", "benchmarks/bench_topics.py --manipulator "
                  f"{args.manipulator} --duration {args.duration:g} --factors 0")
              for r in rows if r["factor"] == 0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
