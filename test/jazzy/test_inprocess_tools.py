"""The in-process controller as a Jazzy user meets it: `ros2 run ... -p controller:=pd`, its
gains described, set and refused by `ros2 param` while the loop runs (conftest.py)."""
from __future__ import annotations

import signal

from rpr_flex_ros.control.laws import TipGains

from integration.harness import assert_clean_exit


def test_ros2_param_describes_sets_and_refuses_the_controllers_gains(jazzy):
    # 1-RPR paced at real time until stopped, its links 1 % damped (the loop then settles,
    # undamped it would leave its stroke after ~4 s): the gains live while it runs
    sim = jazzy.start("run", "rpr_flex_ros", "simulator_node", "--ros-args", "-p",
                      "manipulator:=1rpr", "-p", "controller:=tip", "-p", "duration:=0.0",
                      "-p", "overrides:=[model.damping_ratio=0.01]")
    sim.wait_for_line("publishing from t = 0")
    assert "from controller tip (in process)" in sim.stderr
    described = jazzy.param("describe", "/simulator_node", "gains.beta").stdout
    meta = TipGains.__dataclass_fields__["beta"].metadata
    assert f"Min value: {meta['lo']}" in described and f"Max value: {meta['hi']}" in described
    assert "Live" in described, described
    assert "Double value is: 0.5" in jazzy.param("get", "/simulator_node", "gains.beta").stdout
    for value in ("2.0", "nan"):
        refused = jazzy.param("set", "/simulator_node", "gains.beta", value)
        assert "Setting parameter failed" in refused.stderr + refused.stdout, refused
    done = jazzy.param("set", "/simulator_node", "gains.beta", "0.25")
    assert "Set parameter successful" in done.stdout, done.stdout + done.stderr
    assert "Double value is: 0.25" in jazzy.param("get", "/simulator_node", "gains.beta").stdout
    refused = jazzy.param("set", "/simulator_node", "update_timeout", "1.0")
    assert "update_timeout cannot change while simulator_node runs: the control law is " \
        "built from it at start" in refused.stderr, refused
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim)
    assert "[ERROR]" not in sim.stderr, sim.stderr
