"""Lockstep closed loop through real processes: achieved real-time factor and CPU per process.

For each manipulator runs controller_node and simulator_node (actuation effort, sync
lockstep, real_time_factor 0 = as fast as the loop goes) on a fresh DDS domain over
--duration s of sim time at --rate Hz, and prints the real-time factor by wall time (the
simulator's own figure: sim time / wall time from t = 0 to the last sample) and the CPU time
(user + system, all threads, from /proc) each process spent over the same span. Beside it,
the same loop offline in this process (control.loop.closed_loop's steps: model and law, no
ROS), the ceiling the ROS loop could reach, with the CPU time per sample of the law and of
the model's step apart. Not a test: numbers depend on the machine and its load.

    .venv/bin/python benchmarks/bench_lockstep.py [--manipulators 3rpr 1rpr 2rpr]
        [--duration 2] [--rate 1000] [--law pd]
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

from rpr_flex_ros.control.laws import Controller, measure  # noqa: E402
from rpr_flex_ros.model import params  # noqa: E402
from rpr_flex_ros.model.solver import Simulation  # noqa: E402
from integration.harness import Launcher, assert_clean_exit  # noqa: E402

TARGET, GOAL = 1.0, 2.0  # issue 9: lockstep 3-RPR at 1 kHz on 2 cores
TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (all its threads) so far, s."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def ros_loop(manipulator: str, law: str, duration: float, rate: float, tmp: Path) -> dict:
    launcher = Launcher(tmp / "log")
    try:
        ctrl = launcher.start("controller_node", manipulator=manipulator, law=law,
                              publish_rate=rate)
        sim = launcher.start("simulator_node", manipulator=manipulator, actuation="effort",
                             sync="lockstep", duration=duration, publish_rate=rate,
                             real_time_factor=0.0, marker_rate=0.0)
        procs = {"simulator_node": sim, "controller_node": ctrl}
        sim.wait_for_line("publishing from t = 0")
        start = {name: cpu_seconds(p.popen.pid) for name, p in procs.items()}
        sim.wait_for_line("stopped at t = ", timeout=600)
        cpu = {name: cpu_seconds(p.popen.pid) - start[name] for name, p in procs.items()}
        assert_clean_exit(sim, timeout=600)
        ctrl.signal()
        assert_clean_exit(ctrl)
    finally:
        launcher.close()
    m = re.search(r"after (\d+) samples in ([0-9.]+) s wall: real-time factor ([0-9.]+)",
                  sim.stderr)
    return {"samples": int(m.group(1)), "wall": float(m.group(2)),
            "rtf": float(m.group(3)), "cpu": cpu}


def offline_loop(manipulator: str, law: str, duration: float, rate: float) -> dict:
    """The same loop without ROS (control.loop.closed_loop's steps, timed apart): CPU time
    per sample of the law and of the model's step (this thread's process time), ms."""
    m = params.load(manipulator, {"actuation.mode": "effort"})
    controller, sim = Controller(m, law), Simulation(m)
    spent = {"law": 0.0, "step": 0.0}
    samples = round(duration * rate)
    for k in range(1, samples + 1):
        t0 = time.thread_time()
        u = controller(sim.t, measure(m, sim.y))
        t1 = time.thread_time()
        sim.advance(k / rate, effort=u)
        spent["law"] += t1 - t0
        spent["step"] += time.thread_time() - t1
    out = {key: 1e3 * value / samples for key, value in spent.items()}
    out["rtf"] = 1e3 / rate / (out["law"] + out["step"])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manipulators", nargs="+", default=["3rpr", "1rpr", "2rpr"])
    ap.add_argument("--duration", type=float, default=2.0, help="s of sim time per run")
    ap.add_argument("--rate", type=float, default=1000.0, help="publish_rate, Hz")
    ap.add_argument("--law", default="pd", choices=("pd", "tip"))
    args = ap.parse_args()
    print(f"lockstep closed loop, law {args.law}, {args.duration:g} s sim time at "
          f"{args.rate:g} Hz, controller_node + simulator_node, real_time_factor 0; "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    print(f"{'manipulator':>12} {'RTF (wall)':>10} {'wall s':>7} {'CPU sim s':>9} "
          f"{'CPU ctrl s':>10} | {'offline RTF':>11} {'law ms':>7} {'step ms':>7}")
    for name in args.manipulators:
        with tempfile.TemporaryDirectory() as tmp:
            r = ros_loop(name, args.law, args.duration, args.rate, Path(tmp))
        offline = offline_loop(name, args.law, args.duration, args.rate)
        print(f"{name:>12} {r['rtf']:10.3f} {r['wall']:7.2f} {r['cpu']['simulator_node']:9.2f} "
              f"{r['cpu']['controller_node']:10.2f} | {offline['rtf']:11.2f} "
              f"{offline['law']:7.3f} {offline['step']:7.3f}", flush=True)
    print(f"target: RTF >= {TARGET:g} (goal {GOAL:g}) for 3rpr. CPU s: over the run, per "
          "process; offline: the loop without ROS, CPU ms per sample of law and step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
