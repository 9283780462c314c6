"""Lockstep's one-controller check (drive.effort.Lockstep.check_peers) in-process, on a
graph that is still being discovered: rmw reports a publisher whose node it has not yet
learnt as _NODE_NAME_UNKNOWN_. Seen in CI: the exit-2 line named
`_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_` for /ctrl_a."""
from __future__ import annotations

from types import SimpleNamespace

import pytest
import rclpy

from rpr_flex_ros.errors import PeerError
from rpr_flex_ros.nodes import simulator
from rpr_flex_ros.nodes.drive import effort
from rpr_flex_ros.ros_env import ros_env


def info(name: str):
    return SimpleNamespace(node_name=name, node_namespace="/")


UNKNOWN = SimpleNamespace(node_name=effort.UNKNOWN_NODE,
                          node_namespace="_NODE_NAMESPACE_UNKNOWN_")


@pytest.fixture
def node(tmp_path, monkeypatch):
    for key, value in ros_env(log_dir=tmp_path / "roslog").items():
        monkeypatch.setenv(key, value)
    rclpy.init(args=["--ros-args", "-p", "manipulator:=1rpr", "-p", "actuation:=effort",
                     "-p", "sync:=lockstep"])
    sim = simulator.SimulatorNode()
    yield sim
    sim.destroy_node()
    rclpy.try_shutdown()


def graph(node, monkeypatch, *answers):
    """The graph answers each look with the next list (the last one from then on)."""
    looks = []

    def publishers(_topic):
        looks.append(1)
        return answers[min(len(looks), len(answers)) - 1]
    monkeypatch.setattr(node, "get_publishers_info_by_topic", publishers)
    return looks


def test_a_publisher_seen_before_its_node_is_named_once_discovered(node, monkeypatch):
    looks = graph(node, monkeypatch, [info("ctrl_a"), UNKNOWN], [info("ctrl_a"), UNKNOWN],
                  [info("ctrl_a"), info("ctrl_b")])
    with pytest.raises(PeerError, match=r"^lockstep: 2 nodes publish /rpr/effort_command "
                                        r"\(/ctrl_a, /ctrl_b\): one controller per loop"):
        node.source.check_peers()
    assert len(looks) == 3


def test_two_unnamed_publishers_are_two(node, monkeypatch):
    # never named within NAME_WAIT: each unknown endpoint counts (a set of names would
    # make them one, and the check would pass)
    monkeypatch.setattr(effort, "NAME_WAIT", 0.2)
    graph(node, monkeypatch, [UNKNOWN, UNKNOWN])
    with pytest.raises(PeerError, match=r"2 nodes publish /rpr/effort_command \(a node not "
                                        r"yet named, a node not yet named\)"):
        node.source.check_peers()


def test_one_controller_passes(node, monkeypatch):
    graph(node, monkeypatch, [UNKNOWN], [info("ctrl_a")])
    node.source.check_peers()  # no error: one node, named on the second look
