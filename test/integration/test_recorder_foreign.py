"""A foreign publisher on a recorded topic, of a type this install does not have (issue 17:
simulation_interfaces/msg/SimulationState on /rpr/effort_command stopped all recording with
`[FATAL] Exception in 'timers' callback`): the recorder records what is recordable, names
the foreign publisher once, and finishes a readable bag. The foreign node runs in the Jazzy
venv (simulation_interfaces installed), the recorder in the project venv (not installed)."""
from __future__ import annotations

import subprocess
import sys

import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.bag.reader import Bag

from .harness import ROOT, Proc, assert_clean_exit, jazzy_env

FOREIGN = """
import sys, time
import rclpy
from simulation_interfaces.msg import SimulationState
from rpr_flex_ros.nodes import qos
rclpy.init()
node = rclpy.create_node("foreign")
pub = node.create_publisher(SimulationState, sys.argv[1], qos.STATE)
print("foreign: up", file=sys.stderr, flush=True)
while True:
    pub.publish(SimulationState(state=1))
    time.sleep(0.01)
"""
COUNT, RATE = 500, 1000.0
RECORDED = [topics.CLOCK.name, topics.PLATFORM_POSE.name, topics.JOINT_STATES.name,
            topics.EFFORT_COMMAND.name]


@pytest.mark.parametrize("foreign_on", [topics.EFFORT_COMMAND.name, topics.JOINT_STATES.name])
def test_a_foreign_type_on_a_recorded_topic_is_named_once(launch, tmp_path, foreign_on):
    # on /rpr/effort_command nothing else publishes: nothing of it is recorded; on
    # /rpr/joint_states the test publisher's JointStates are, beside the foreign publisher
    try:
        python, env = jazzy_env(launch.__self__.env)
    except LookupError as exc:
        pytest.skip(str(exc))
    bag = tmp_path / "run.mcap"
    rec = launch("recorder_node", output=str(bag), topics=RECORDED)
    foreign = Proc([python, "-c", FOREIGN, foreign_on.lstrip("/")], env)
    try:
        foreign.wait_for_line("foreign: up")
        rec.wait_for_line(f"not recording the publisher\\(s\\) of "
                          f"simulation_interfaces/msg/SimulationState on {foreign_on}")
        pub = subprocess.run([sys.executable, str(ROOT / "test" / "bag" / "publisher.py"),
                              str(COUNT), str(RATE)], env=launch.__self__.env,
                             capture_output=True, text=True, timeout=120)
        assert pub.stderr.split() == ["started", str(COUNT)], pub.stderr
    finally:
        foreign.kill()
    rec.signal()
    assert_clean_exit(rec)
    assert "FATAL" not in rec.stderr
    assert rec.stderr.count("not recording the publisher(s) of") == 1, rec.stderr
    with Bag(bag) as b:
        counts = b.counts
        assert all(kind != "simulation_interfaces/msg/SimulationState"
                   for kind in b.topics.values())
    for name in (topics.CLOCK.name, topics.PLATFORM_POSE.name, topics.JOINT_STATES.name):
        assert counts.get(name) == COUNT, counts
    assert topics.EFFORT_COMMAND.name not in counts
