"""simulator_node's in-process controller parameters, in this process (no DDS peer needed):
controller and the plugin's gains.NAME are declared with unit and range (what `ros2 param
describe` shows), a live gain is checked by the plugin's Gains (finite, in range) before it
is handed to the loop, and a fixed parameter of the law says why it is fixed."""
from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter

from rpr_flex_ros.nodes import simulator

from .harness import ROOT


@pytest.fixture
def node(ros, monkeypatch):
    """make(*overrides) -> a SimulatorNode built from those -p overrides (the hostile
    plugins importable); destroyed after."""
    monkeypatch.syspath_prepend(str(ROOT / "test" / "control_plugins"))
    made = []

    def make(*overrides: str):
        rclpy.try_shutdown()
        rclpy.init(args=["--ros-args", *[a for o in overrides for a in ("-p", o)]])
        made.append(simulator.SimulatorNode())
        return made[-1]
    yield make
    for n in made:
        n.destroy_node()


def test_the_gains_are_described_with_unit_and_range(node):
    sim = node("controller:=tip", "manipulator:=2rpr")
    d = sim.describe_parameter("gains.kp_rho")
    assert "[N/m]" in d.description and "Live" in d.description
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == \
        (0.0, 1e7)
    assert sim.get_parameter("gains.alpha").value == 1.0  # TipGains' default
    assert sim.m.effort_mode  # a controller drives efforts, whatever actuation says
    fixed = sim.set_parameters([Parameter("controller", value="pd")])[0]
    assert not fixed.successful and "the control law is built from it at start" in fixed.reason


def test_a_live_gain_is_checked_before_the_loop_sees_it(node):
    sim = node("controller:=hostile:Unbounded")
    assert sim.describe_parameter("gains.k").floating_point_range == []  # no range: rclpy
    for value in (math.nan, math.inf):                                  # checks nothing
        result = sim.set_parameters([Parameter("gains.k", value=value)])[0]
        assert not result.successful and result.reason == \
            f"gains.k: expected a finite number, got {value}", result.reason
    assert sim.source.pending_gains is None and sim.source.plugin.gains.k == 1.0
    assert sim.set_parameters([Parameter("gains.k", value=-5.0)])[0].successful
    assert sim.source.pending_gains.k == -5.0 and sim.source.plugin.gains.k == 1.0
    sim.source._apply_pending()  # the loop, before its next update
    assert sim.source.plugin.gains.k == -5.0 and sim.source.pending_gains is None


def test_live_gains_accumulate_until_the_loop_takes_them(node):
    # two sets before the next sample: both reach the plugin, the first is not undone
    sim = node("controller:=tip", "manipulator:=1rpr")
    for name, value in (("gains.kp_rho", 3e4), ("gains.kd_rho", 300.0)):
        assert sim.set_parameters([Parameter(name, value=value)])[0].successful
    sim.source._apply_pending()
    assert sim.set_parameters([Parameter("gains.beta", value=0.25)])[0].successful
    sim.source._apply_pending()
    gains = sim.source.plugin.gains
    assert (gains.kp_rho, gains.kd_rho, gains.beta) == (3e4, 300.0, 0.25)
    assert list(sim.source.plugin.kp[:1]) == [3e4]  # Pd.retune derived the joint gains
