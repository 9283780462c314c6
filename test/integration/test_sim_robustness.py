"""The simulator's executor is never starved, a signal never aborts it, a setting never
freezes its time, and a flood of commands is bounded where it is received (issue 17, class
2), through real processes.

- Nine reset calls before t = 0 (its executor had eight threads, each held by a blocking
  call: the trajectory node's first preview was never taken): the run completes, every
  call answered.
- real_time_factor 1e-6 freezes /clock; 1.0 afterwards makes it flow again at once (the
  waiting sample's deadline was computed once, 1000 s away).
- Paused in effort mode and flooded with commands of 300,000 names (~6 MB each: 100 queued
  grew a simulator by gigabytes): each is dropped undecoded with a line, memory stays
  flat, and the run goes on.
- SIGTERM while a long step request is running: exit 0, the request answered.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from rpr_flex_ros import topics

from .harness import assert_clean_exit, results
from .test_effort_commands import PRISMATIC, error_lines

FLOOD = """
import sys, time
import rclpy
from rpr_flex_ros import topics
from rpr_flex_ros.nodes import messages, qos
count, names = int(sys.argv[1]), int(sys.argv[2])
rclpy.init()
node = rclpy.create_node("flood")
t = topics.EFFORT_COMMAND
pub = node.create_publisher(messages.message_type(t), t.relative, qos.publisher(t))
deadline = time.monotonic() + 60
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
msg = messages.new(t, [f"x{i}" for i in range(names)])
msg.effort = [0.0] * names
for _ in range(count):
    pub.publish(msg)
pub.wait_for_all_acked(rclpy.duration.Duration(seconds=60))
print("flood: sent", file=sys.stderr, flush=True)
"""


def rss_mb(pid: int) -> float:
    status = Path(f"/proc/{pid}/status").read_text()
    return int(next(line.split()[1] for line in status.splitlines()
                    if line.startswith("VmRSS:"))) / 1024


def test_resets_before_t0_starve_nothing(launch, tmp_path):
    sim = launch("simulator_node", manipulator="1rpr", duration=0.05, real_time_factor=0.0,
                 wait_for_subscribers=1, peer_timeout=30.0)
    clients = [launch("control", "reset") for _ in range(9)]
    time.sleep(3.0)  # the calls are in before the run can start (it waits for the probe)
    traj = launch("trajectory_node", manipulator="1rpr")
    probe = launch("probe", str(tmp_path / "probe.pkl"), f"{topics.PLATFORM_POSE.name}=0")
    for client in clients:
        client.wait_for_line("control: done")
    assert_clean_exit(sim)
    assert all(results(client)["reset"][0]["success"] for client in clients)
    for proc in (traj, probe):
        proc.signal()
        assert_clean_exit(proc)


def test_a_live_real_time_factor_acts_at_once(launch):
    sim = launch("simulator_node", manipulator="1rpr", reference_source="internal",
                 real_time_factor=1.0)
    sim.wait_for_line("publishing from t = 0")
    # the first quiet takes what was on its way when the change came
    client = launch("control", "param:/simulator_node:real_time_factor:1e-6", "quiet:1.0",
                    "quiet:1.0", "param:/simulator_node:real_time_factor:1.0", "quiet:1.0")
    client.wait_for_line("control: done")
    _, frozen, flowing = (q["clock_messages"] for q in results(client)["quiet"])
    assert frozen <= 1 and flowing >= 20, (frozen, flowing)  # 1000 at 1 kHz, unloaded
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim)


def test_a_flood_of_huge_commands_is_dropped_where_it_is_received(launch, tmp_path):
    sim = launch("simulator_node", manipulator=PRISMATIC, actuation="effort", sync="free",
                 reference_source="internal", start_paused="true", duration=0.01)
    sim.wait_for_line("publishing from t = 0")
    time.sleep(1.0)
    before = rss_mb(sim.popen.pid)
    flood = subprocess.run([sys.executable, "-c", FLOOD, "40", "300000"], env=sim_env(launch),
                           capture_output=True, text=True, timeout=300)
    assert "flood: sent" in flood.stderr, flood.stderr
    time.sleep(1.0)
    grown = rss_mb(sim.popen.pid) - before
    refused = [line for line in error_lines(sim) if "more than the 65536" in line]
    assert refused and len(refused) <= 3, sim.stderr  # one line per NOTICE s
    assert grown < 100.0, grown  # 40 queued: > 240 MB
    client = launch("control", "play")
    client.wait_for_line("control: done")
    assert_clean_exit(sim)


def test_sigterm_during_a_long_step_exits_cleanly(launch):
    sim = launch("simulator_node", manipulator="1rpr", reference_source="internal",
                 start_paused="true", step_count=1_000_000, real_time_factor=0.0)
    sim.wait_for_line("publishing from t = 0")
    client = launch("control", "step")
    time.sleep(2.0)  # the step request is in and running
    sim.signal(signal.SIGTERM)
    assert_clean_exit(sim)
    client.wait_for_line("control: done")
    (step,) = results(client)["step"]
    assert not step["success"] and "ended after" in step["message"], step


def sim_env(launch) -> dict:
    """The environment (domain) of the processes launch starts."""
    return launch.__self__.env
