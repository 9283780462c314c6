"""A live change the run could not take is refused before it is made (issue 19): with the
Jazzy tools, `ros2 param set /trajectory_node frequency 30.0` on a running 3-RPR pipeline
(the kinematic check passes it; the flexible links would carry chain 2 past its stroke) is
refused in one line naming chain 2, the simulator runs on, and a reachable change made
after it is taken: the reference the run follows is the model's plan with that one change,
to 1e-12 m."""
from __future__ import annotations

import re
import signal
import time

import numpy as np

from rpr_flex_ros import topics
from rpr_flex_ros.model import params
from rpr_flex_ros.model.trajectory import Plan
from rpr_flex_ros.nodes import messages

from integration.harness import assert_clean_exit, read_probe, stamp_ns
from .tools import TIMEOUT

AFTER_BLEND = 0.15  # s of sim time recorded after the accepted change's blend


def _sim_time(jazzy) -> float:
    """The pipeline's /clock now, s (one `ros2 topic echo --once`)."""
    done = jazzy.ros2("topic", "echo", "--once", "--no-daemon", "/clock")
    sec, nanosec = (int(re.search(rf"{k}: (\d+)", done.stdout).group(1))
                    for k in ("sec", "nanosec"))
    return sec + nanosec * 1e-9


def test_a_change_that_would_end_the_run_is_refused_and_a_reachable_one_is_taken(jazzy,
                                                                                  tmp_path):
    out = tmp_path / "probe.pkl"
    probe = jazzy.probe(out, f"{topics.REFERENCE_POSE.name}=0")
    traj = jazzy.start("run", "rpr_flex_ros", "trajectory_node", "--ros-args", "-p",
                       "manipulator:=3rpr", "-p", "wait_for_subscribers:=1")
    sim = jazzy.start("run", "rpr_flex_ros", "simulator_node", "--ros-args", "-p",
                      "manipulator:=3rpr", "-p", "duration:=0.0", "-p",
                      "real_time_factor:=0.5")
    sim.wait_for_line("publishing from t = 0", timeout=TIMEOUT)
    refused = jazzy.param("set", "/trajectory_node", "frequency", "30.0")
    lines = [line for line in refused.stdout.splitlines() + refused.stderr.splitlines()
             if "refused" in line]
    assert len(lines) == 1 and re.search(
        r"Setting parameter failed: refused, the trajectory is unchanged: the simulator's "
        r"look-ahead from t = [0-9.]+ s: chain 2 would leave its stroke after t = [0-9.]+ "
        r"s, rho_2 = [0-9.]+ m, [0-9.]+ mm past l = 0.2 m$", lines[0]), refused
    assert "Double value is: 10.0" in jazzy.param("get", "/trajectory_node", "frequency").stdout
    done = jazzy.param("set", "/trajectory_node", "radius", "0.02")
    assert "Set parameter successful" in done.stdout, done.stdout + done.stderr
    line = traj.wait_for_line(r"blend from t = ([0-9.e-]+) s over 0.05 s \(integrated ahead "
                              r"by the simulator to t = ([0-9.e-]+) s\)")
    start = float(line.group(1))
    while _sim_time(jazzy) < start + 0.05 + AFTER_BLEND:
        assert sim.popen.poll() is None, sim.stderr  # the run goes on
        time.sleep(0.2)
    for proc in (sim, traj, probe):
        proc.signal(signal.SIGINT)
        assert_clean_exit(proc, timeout=TIMEOUT)
    assert "ERROR" not in sim.stderr
    plan = Plan(params.load("3rpr")).changed(start, 0.05, radius=0.02)
    refs = read_probe(out)[0][topics.REFERENCE_POSE.name]
    t = np.array([stamp_ns(r) for r in refs]) / messages.NS
    xy = np.array([[r.pose.position.x, r.pose.position.y] for r in refs])
    assert t[-1] > plan.settled + AFTER_BLEND / 2
    assert np.abs(xy - plan.reference(t).pos[:, :2]).max() < 1e-12  # rounding of the stamps
