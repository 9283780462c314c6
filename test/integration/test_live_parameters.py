"""Node parameters in-process (no DDS peer needed): descriptors from the model's metadata,
defaults from the manipulator file, live changes through rclpy's set_parameters, refusals,
and the change list a controller_node follows."""
from __future__ import annotations

import json
import math
import warnings

import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter
from std_msgs.msg import String

from rpr_flex_ros.errors import ParameterError
from rpr_flex_ros.model import params
from rpr_flex_ros.nodes import controller, messages, trajectory


def _node(*overrides: str):
    rclpy.try_shutdown()
    rclpy.init(args=["--ros-args", *[a for o in overrides for a in ("-p", o)]])
    return trajectory.TrajectoryNode()


def test_defaults_come_from_the_manipulator_file(ros, tmp_path):
    data = params.load("1rpr").to_dict()
    data["trajectory"].update(radius=0.02, frequency=4.0)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    node = _node(f"manipulator:={path}")
    assert node.get_parameter("radius").value == 0.02
    assert node.get_parameter("frequency").value == 4.0
    centre = node.get_parameter("centre")  # the file's null: an explicit empty array, so
    assert (centre.type_, list(centre.value)) == (Parameter.Type.DOUBLE_ARRAY, [])  # it dumps
    node.destroy_node()


def test_the_range_is_the_models(ros):
    # the YAML's limit (radius >= 0, model/params.py) is the node's: no 0..1 m of its own
    node = _node("manipulator:=1rpr")
    d = node.describe_parameter("radius")
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == \
        (0.0, params.MAX_LENGTH)
    d = node.describe_parameter("orientation")
    assert d.floating_point_range[0].to_value == pytest.approx(math.pi, abs=0)
    node.destroy_node()
    with pytest.raises(ParameterError, match=r"parameter radius rejected .* 0\.\.100 m"):
        _node("manipulator:=1rpr", "radius:=-0.01")


def test_a_reachable_change_is_taken_and_blends_after_the_preview(ros):
    node = _node("manipulator:=1rpr")
    end = node.preview_span[1] / node.rate     # the t = 0 preview is out
    result = node.set_parameters([Parameter("radius", value=0.02)])[0]
    assert result.successful, result.reason
    change = node.plan.changes[-1]
    assert (change.start, change.blend_time, change.new.radius) == (end, 0.05, 0.02)
    node.destroy_node()


def test_an_unreachable_change_is_refused_and_nothing_moves(ros):
    node = _node("manipulator:=1rpr")
    result = node.set_parameters([Parameter("radius", value=0.3)])[0]
    assert not result.successful
    assert result.reason.startswith("refused, the trajectory is unchanged: trajectory leaves "
                                    "the workspace: chain 1")
    assert node.plan.changes == () and node.get_parameter("radius").value == 0.03
    node.destroy_node()


@pytest.mark.parametrize("name, value, why", [
    ("centre", [math.nan, 0.0], "trajectory.centre[0]: expected a finite number, got nan"),
    ("centre", [0.0], "trajectory.centre: expected 2 values, got 1"),
    # out of the field's range (params: the parameter's descriptor), refused by rclpy; they
    # were a 3.6e13-sample check (1e12 Hz) and poses that overflowed (radius 1e308)
    ("frequency", 1e12, "Parameter frequency out of range Min: 0.0, Max: 10000.0"),
    ("frequency", 1e308, "Parameter frequency out of range"),
    ("radius", 1e308, "Parameter radius out of range"),
])
def test_a_hostile_change_is_refused_in_one_line(ros, name, value, why):
    node = _node("manipulator:=3rpr")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning of numpy on the node's stderr
        result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful
    assert why in result.reason, result.reason
    assert node.plan.changes == ()
    node.destroy_node()


def test_changes_are_bounded_as_a_controller_takes_them(ros):
    node = _node("manipulator:=3rpr")
    for k in range(messages.MAX_CHANGES):  # a long session's changes (fast: no checks)
        node.plan = node.plan.changed(0.1 * k, 0.05, radius=0.02 + 1e-6 * (k % 2))
    result = node.set_parameters([Parameter("radius", value=0.025)])[0]
    assert (result.successful, result.reason) == (False, "refused, the trajectory is "
                                                  "unchanged: 1000 live changes are the most "
                                                  "this node takes")
    node.destroy_node()


def test_a_fixed_parameter_is_refused_naming_why(ros):
    node = _node("manipulator:=1rpr")
    result = node.set_parameters([Parameter("preview_horizon", value=0.1)])[0]
    assert not result.successful
    assert result.reason == ("preview_horizon cannot change while trajectory_node runs: "
                             "the preview length is set at start")
    assert node.get_parameter("preview_horizon").value == 0.05
    node.destroy_node()


class Errors:
    """Stands for a node's logger: keeps the error lines."""

    def __init__(self):
        self.lines = []

    def error(self, text, **_):
        self.lines.append(text)

    def info(self, text, **_):
        pass


def test_the_controller_follows_the_trajectory_nodes_change_list(ros):
    rclpy.try_shutdown()
    rclpy.init(args=["--ros-args", "-p", "manipulator:=3rpr"])
    traj, ctrl = trajectory.TrajectoryNode(), controller.ControllerNode()
    errors = Errors()
    ctrl.get_logger = lambda: errors
    ctrl.changes.log = errors  # the change list's lines (nodes.changes)
    for name, value in (("radius", 0.02), ("frequency", 5.0)):
        assert traj.set_parameters([Parameter(name, value=value)])[0].successful
    listed = messages.trajectory_changes(traj.trajectory_id, traj.plan.changes)
    ctrl._on_changes(listed)
    # the same plan, blend starts and phases included (Change is a value)
    assert ctrl.changes.plan.changes == traj.plan.changes and len(traj.plan.changes) == 2
    assert errors.lines == []

    # one that starts before the sample last answered: taken, and said to be late
    ctrl.answered = 10.0
    assert traj.set_parameters([Parameter("orientation", value=0.5)])[0].successful
    ctrl._on_changes(messages.trajectory_changes(traj.trajectory_id, traj.plan.changes))
    assert ctrl.changes.plan.changes == traj.plan.changes
    late = traj.plan.changes[-1].start
    assert errors.lines == [f"trajectory change from t = {late:g} s came after this node had "
                            "answered t = 10 s: those samples tracked the former reference"]

    # another circle's changes, or a list that is not one: ignored, the plan kept
    kept = ctrl.changes.plan
    for msg, why in ((messages.trajectory_changes("0" * 12, traj.plan.changes),
                      "(trajectory=000000000000) that is not this node's"),
                     (String(data='{"trajectory": "x", "changes": 5}'), "not a trajectory "
                      "change list (TypeError"),
                     (String(data="[]"), "not a trajectory change list (TypeError"),
                     (edited(traj, blend_time_s=1e-300), "blend_time_s = 1e-300 s is not "
                      "0.001..10 s"),
                     (edited(traj, start_s=-1.0), "start_s = -1 s is before t = 0"),
                     (edited(traj, frequency_hz=-5.0), "trajectory.frequency = -5.0 Hz is out "
                      "of range"),
                     (edited(traj, radius_m=math.nan), "radius_m = nan is not a finite"),
                     (String(data=" " * (messages.MAX_CHANGES_TEXT + 1)), "1000001 characters, "
                      "more than 1000000")):
        errors.lines.clear()
        ctrl._on_changes(msg)
        assert ctrl.changes.plan is kept
        [line] = errors.lines
        assert line.startswith("ignoring /rpr/trajectory_changes: ") and why in line, line
    traj.destroy_node()
    ctrl.destroy_node()


def edited(traj, **values) -> String:
    """traj's change list with its last change's values replaced (a foreign peer's)."""
    data = json.loads(messages.trajectory_changes(traj.trajectory_id, traj.plan.changes).data)
    data["changes"][-1].update(values)
    return String(data=json.dumps(data))
