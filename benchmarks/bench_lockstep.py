"""Lockstep closed loop through real processes: achieved real-time factor and CPU per process.

For each manipulator runs controller_node and simulator_node (actuation effort, sync
lockstep, real_time_factor 0 = as fast as the loop goes) on a fresh DDS domain over
--duration s of sim time at --rate Hz, and prints the real-time factor by wall time (the
simulator's own figure: sim time / wall time from t = 0 to the last sample) and the CPU time
(user + system, all threads, from /proc) each process spent over the same span. Beside it,
the same loop offline in this process (control.loop.closed_loop's steps: model and law, no
ROS), the ceiling the ROS loop could reach, with the CPU time per sample of the law and of
the model's step apart; and the floor that ROS itself sets: the round trip of one state
message out and one command back between two processes (this one and an echo node on the
events executor, as the controller), no computation, with the messages of the 3-RPR loop.
Not a test: numbers depend on the machine and its load.

    .venv/bin/python benchmarks/bench_lockstep.py [--manipulators 3rpr 1rpr 2rpr]
        [--duration 2] [--rate 1000] [--law pd] [--set solver.atol=1e-6 ...]
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # the test harness

from rpr_flex_ros import schema  # noqa: E402
from rpr_flex_ros.control.loading import configured  # noqa: E402
from rpr_flex_ros.control.plugin import Sensors  # noqa: E402
from rpr_flex_ros.model import params  # noqa: E402
from rpr_flex_ros.model.layout import Layout  # noqa: E402
from rpr_flex_ros.model.solver import Simulation  # noqa: E402
from integration.harness import Launcher, assert_clean_exit  # noqa: E402
from rpr_flex_ros.ros_env import ros_env  # noqa: E402

ECHO = "--echo"  # hidden mode: this script as the round trip's echo node

TARGET, GOAL = 1.0, 2.0  # issue 9: lockstep 3-RPR at 1 kHz on 2 cores
TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (all its threads) so far, s."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def ros_loop(manipulator: str, law: str, duration: float, rate: float, tmp: Path,
             overrides: list[str]) -> dict:
    launcher = Launcher(tmp / "log")
    extra = {"overrides": overrides} if overrides else {}
    try:
        ctrl = launcher.start("controller_node", manipulator=manipulator, law=law,
                              publish_rate=rate, **extra)
        sim = launcher.start("simulator_node", manipulator=manipulator, actuation="effort",
                             sync="lockstep", duration=duration, publish_rate=rate,
                             real_time_factor=0.0, marker_rate=0.0, **extra)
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


def offline_loop(manipulator: str, law: str, duration: float, rate: float,
                 overrides: list[str]) -> dict:
    """The same loop without ROS (control.loop.closed_loop's steps, timed apart): CPU time
    per sample of the law and of the model's step (this thread's process time), ms."""
    m = params.load(manipulator, {"actuation.mode": "effort",
                                  **dict(schema.parse_override(o) for o in overrides)})
    controller, sim = configured(m, law, rate=rate), Simulation(m)
    sensors = Sensors(m, controller.reads)
    spent = {"law": 0.0, "step": 0.0}
    samples = round(duration * rate)
    for k in range(1, samples + 1):
        t0 = time.thread_time()
        u = controller.update(sim.t, sensors(sim.y))
        t1 = time.thread_time()
        sim.advance(k / rate, effort=u)
        spent["law"] += t1 - t0
        spent["step"] += time.thread_time() - t1
    out = {key: 1e3 * value / samples for key, value in spent.items()}
    out["rtf"] = 1e3 / rate / (out["law"] + out["step"])
    return out


def echo(parent: int) -> int:
    """The echo node: answers every state message with a command of the same stamp, until
    its parent (the bench) is gone."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rpr_flex_ros import topics
    from rpr_flex_ros.nodes import messages, qos
    rclpy.init()
    node = Node("bench_echo")
    pub = node.create_publisher(messages.message_type(topics.EFFORT_COMMAND),
                                topics.EFFORT_COMMAND.relative, qos.publisher(topics.EFFORT_COMMAND))
    out = messages.new(topics.EFFORT_COMMAND, ("rho_1", "theta_1", "phi_p"))
    effort = [1.0, 2.0, 3.0]
    node.create_subscription(
        messages.message_type(topics.JOINT_STATES), topics.JOINT_STATES.relative,
        lambda msg: pub.publish(messages.set_effort(out, messages.to_ns(msg.header.stamp),
                                                    effort)),
        qos.subscriber(topics.JOINT_STATES))
    executor = EventsExecutor()
    executor.add_node(node)
    while os.getppid() == parent:
        executor.spin_once(timeout_sec=0.05)
    return 0


def round_trip(samples: int, tmp: Path) -> dict:
    """Wall and CPU (this process) time of one state out and one command back, ms: the
    lockstep loop's floor, taken as the simulator takes its commands (nodes.taker)."""
    import rclpy
    from rclpy.node import Node
    from rpr_flex_ros import topics
    from rpr_flex_ros.nodes import cdr, messages, qos
    from rpr_flex_ros.nodes.taker import Taker
    env = ros_env(log_dir=tmp / "log")
    for key in ("ROS_DOMAIN_ID", "ROS_LOG_DIR", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                "FASTRTPS_DEFAULT_PROFILES_FILE"):
        if key in env:
            os.environ[key] = env[key]
    peer = subprocess.Popen([sys.executable, __file__, ECHO, str(os.getpid())], env=env)
    rclpy.init()
    try:
        node = Node("bench_ping")
        pub = node.create_publisher(messages.message_type(topics.JOINT_STATES),
                                    topics.JOINT_STATES.relative, qos.publisher(topics.JOINT_STATES))
        command = topics.EFFORT_COMMAND
        taker = Taker(node, messages.message_type(command), command.relative,
                      qos.subscriber(command), command.max_bytes, lambda _size: None)
        deadline = time.monotonic() + 30
        while (pub.get_subscription_count() < 1 or taker.get_publisher_count() < 1) \
                and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)  # discovery settled
        state = cdr.JointState(Layout(3, 0).joint_names, cdr.STATE)  # as the simulator
        values = [0.1] * 7
        wall, cpu = time.perf_counter(), time.process_time()
        for k in range(samples):
            pub.publish(state.encode(k, values, values, values))
            while not any(messages.to_ns(m.header.stamp) == k for m, _ in taker.take(1.0)):
                pass
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    finally:
        rclpy.try_shutdown()
        peer.kill()
        peer.wait()
    return {"wall": 1e3 * wall / samples, "cpu": 1e3 * cpu / samples}


def main() -> int:
    if sys.argv[1:2] == [ECHO]:
        return echo(int(sys.argv[2]))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manipulators", nargs="+", default=["3rpr", "1rpr", "2rpr"])
    ap.add_argument("--duration", type=float, default=2.0, help="s of sim time per run")
    ap.add_argument("--rate", type=float, default=1000.0, help="publish_rate, Hz")
    ap.add_argument("--law", default="pd", choices=("pd", "tip"))
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="model overrides of both nodes and the offline loop")
    ap.add_argument("--round-trips", type=int, default=3000, help="0 = no floor measurement")
    ap.add_argument("--page-rows", action="store_true",
                    help="end with the runs as performance page rows (page_rows.py)")
    args = ap.parse_args()
    page = []
    print(f"lockstep closed loop, law {args.law}, {args.duration:g} s sim time at "
          f"{args.rate:g} Hz, controller_node + simulator_node, real_time_factor 0"
          f"{', ' + ' '.join(args.set) if args.set else ''}; "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    print(f"{'manipulator':>12} {'RTF (wall)':>10} {'wall s':>7} {'CPU sim s':>9} "
          f"{'CPU ctrl s':>10} | {'offline RTF':>11} {'law ms':>7} {'step ms':>7}")
    for name in args.manipulators:
        with tempfile.TemporaryDirectory() as tmp:
            r = ros_loop(name, args.law, args.duration, args.rate, Path(tmp), args.set)
        offline = offline_loop(name, args.law, args.duration, args.rate, args.set)
        print(f"{name:>12} {r['rtf']:10.3f} {r['wall']:7.2f} {r['cpu']['simulator_node']:9.2f} "
              f"{r['cpu']['controller_node']:10.2f} | {offline['rtf']:11.2f} "
              f"{offline['law']:7.3f} {offline['step']:7.3f}", flush=True)
        page.append((name, r, offline))
    print(f"target: RTF >= {TARGET:g} (goal {GOAL:g}) for 3rpr. CPU s: over the run, per "
          "process; offline: the loop without ROS, CPU ms per sample of law and step")
    if args.round_trips:
        with tempfile.TemporaryDirectory() as tmp:
            floor = round_trip(args.round_trips, Path(tmp))
        print(f"ROS floor: one state out, one command back (no computation), "
              f"{args.round_trips} round trips: {floor['wall']:.3f} ms wall, "
              f"{floor['cpu']:.3f} ms CPU on the sending side; a loop of step + law + this "
              f"round trip runs at most at RTF {1e3 / args.rate / (floor['wall'] + offline['law'] + offline['step']):.2f}")
    if args.page_rows:
        from page_rows import emit, row
        emit([row(f"Lockstep closed loop: controller_node + simulator_node, law {args.law}",
                  f"{name} real-time factor (wall), {args.duration:g} s at {args.rate:g} Hz",
                  f"{r['rtf']:.2f}", f"offline loop (no ROS) {offline['rtf']:.2f}",
                  f">= {TARGET:g} (goal {GOAL:g})",
                  f"benchmarks/bench_lockstep.py --manipulators {name}")
              for name, r, offline in page])
    return 0


if __name__ == "__main__":
    sys.exit(main())
