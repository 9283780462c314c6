"""Parameters as the standard ROS tools read them (nodes/parameters.py): every declared one
has a value, a set of an undeclared name names the nearest declared one, and `NODE --help`
lists the specs and exits 0 without starting a node. The real `ros2 param dump | set` are
in test/jazzy/test_parameter_dump.py."""
from __future__ import annotations

import subprocess
import sys

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from rpr_flex_ros.nodes import parameters, recorder, start

SPECS = {"simulator": parameters.SIMULATOR, "trajectory": parameters.TRAJECTORY,
         "controller": parameters.CONTROLLER, "recorder": recorder.RECORDER}


@pytest.mark.parametrize("node, extra", [("simulator", {}), ("trajectory", {}),
                                         ("controller", {}), ("recorder", {}),
                                         ("recorder", {"manipulator": "2rpr"})])
def test_no_declared_parameter_is_left_unset(ros, node, extra):
    """rclpy's GetParameters of several names answers nothing when one is unset, so `ros2
    param dump` printed {}: every declared parameter has a value of its declared type."""
    n = Node("probe", parameter_overrides=[Parameter(k, value=v) for k, v in extra.items()])
    values = parameters.declare(n, SPECS[node])
    declared = [p for p in n._parameters.values()]
    assert all(p.type_ is not Parameter.Type.NOT_SET for p in declared), \
        [p.name for p in declared if p.type_ is Parameter.Type.NOT_SET]
    got = n.get_parameters([p.name for p in declared])  # several at once, as dump asks
    assert len(got) == len(declared)
    # an unset array reads as None in the node, as before (an empty one of its type outside)
    arrays = [s.name for s in SPECS[node] if s.array_type and s.name in values]
    assert arrays and all(values[a] is None for a in arrays if not extra.get(a))
    assert all(n.get_parameter(a).type_ is next(s.array_type for s in SPECS[node]
                                                if s.name == a) for a in arrays)
    n.destroy_node()


def test_a_set_of_an_undeclared_name_names_the_nearest_one(ros):
    n = Node("simulator_node")
    parameters.declare(n, parameters.SIMULATOR, lambda live: None)
    with pytest.raises(parameters.UnknownParameter) as refused:
        n.set_parameters([Parameter("real_time_factr", value=2.0)])
    assert str(refused.value) == ("unknown parameter 'real_time_factr' refused: simulator_node "
                                  "declares no such parameter (did you mean "
                                  "'real_time_factor'?)")
    assert n.set_parameters([Parameter("real_time_factor", value=2.0)])[0].successful
    n.destroy_node()


@pytest.mark.parametrize("node", start.NODES)
def test_help_lists_the_parameters_and_starts_nothing(node):
    done = subprocess.run([sys.executable, "-m", "rpr_flex_ros.nodes.start", node, "--help"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"usage: {node}_node ")
    listed = [line.split()[0] for line in done.stdout.splitlines() if line.startswith("  ")
              and not line.startswith("      ")]
    assert listed == [s.name for s in SPECS[node]]
    assert done.stderr == ""  # no node came up to log anything
