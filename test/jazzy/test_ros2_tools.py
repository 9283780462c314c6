"""The package as a Jazzy user meets it: colcon-built, started by `ros2 launch` / `ros2 run`,
changed and inspected by `ros2 param`, watched by `ros2 topic hz` (conftest.py)."""
from __future__ import annotations

import dataclasses
import re
import signal
import time

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.model.trajectory import Plan
from rpr_flex_ros.nodes import messages

from integration.harness import assert_clean_exit, read_probe, stamp_ns
from .tools import TIMEOUT, paced_rate, rate, rates

LAUNCH = ("launch", "rpr_flex_ros", "pipeline.launch.py")
EXIT_ERROR = 2
# the pacing is exact on average; 15 % for the reception jitter of a subscriber (ros2 topic
# hz) on a loaded machine (bursts of queued messages)
RATE_TOLERANCE = 0.15


def test_the_pipeline_launch_ends_after_duration_with_code_0(jazzy):
    done = jazzy.ros2(*LAUNCH, "manipulator:=1rpr", "duration:=0.05", "real_time_factor:=0.0")
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    assert "stopped at t = 0.05 s after 51 samples" in out
    assert "simulator_node exited with code 0" in out
    assert "Traceback" not in out


def test_the_pipeline_launch_ends_with_the_simulators_fault_code(jazzy, tmp_path,
                                                                 stroke_exit_centre):
    # chain 2 of the 2-RPR 0.05 mm inside its stroke (test/conftest.py): the flexible motion
    # pushes it out, the simulator exits 2 and so does ros2 launch, trajectory node and all
    x, y = stroke_exit_centre
    params_file = tmp_path / "fault.yaml"
    params_file.write_text("/**:\n  ros__parameters:\n    manipulator: 2rpr\n"
                           f"    duration: 0.1\n    real_time_factor: 0.0\n"
                           f"    centre: [{x!r}, {y!r}]\n")
    done = jazzy.ros2(*LAUNCH, f"params_file:={params_file}")
    out = done.stdout + done.stderr
    assert done.returncode == EXIT_ERROR, out
    assert "chain 2 left its stroke" in out
    assert f"simulator_node exited with code {EXIT_ERROR}" in out
    assert "Traceback" not in out


@pytest.mark.parametrize("loop", ["", "lockstep"])
def test_the_launch_closes_the_loop_and_records_it(jazzy, tmp_path, loop):
    """law:=pd: the simulator runs the law in its own loop (default), or controller_node
    drives it in lockstep (loop:=lockstep), and the bag holds the offline closed loop's
    efforts bit for bit and says how the loop ran: also when no manipulator:= names what the
    nodes run (their default, 3rpr), with the params file's overrides as the nodes ran
    them."""
    bag_path, duration = tmp_path / "loop.mcap", 0.05
    params_file = tmp_path / "loop.yaml"
    params_file.write_text("/**:\n  ros__parameters:\n    duration: 0.05\n"
                           "    overrides: ['trajectory.radius=0.025']\n")
    done = jazzy.ros2(*LAUNCH, f"params_file:={params_file}", "law:=pd", "record:=true",
                      f"output:={bag_path}", *([f"loop:={loop}"] if loop else []))
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    assert ("controller_node" in out) == (loop == "lockstep"), out
    assert "[ERROR]" not in out and "Traceback" not in out
    m = params.load("3rpr", {"actuation.mode": "effort", "trajectory.radius": 0.025})
    offline = closed_loop(m, "pd", duration, 1000.0)
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    with Bag(bag_path) as bag:
        joints = [msg for _, msg in bag.decoded([topics.JOINT_STATES.name])]
        commands = [msg for _, msg in bag.decoded([topics.EFFORT_COMMAND.name])]
        control = bag.control()
        package = bag.package()
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    assert len(effort) == len(offline.effort) == round(duration * 1000.0) + 1
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])
    assert len(commands) >= len(effort) - 1  # every sample answered (the last one may be too)
    assert (control["sync"], control["law"]) == (loop or "in-process", "pd")
    assert package["manipulator"] == "3rpr"
    assert package["parameters"]["actuation"]["mode"] == "effort"
    assert package["parameters"]["trajectory"]["radius"] == 0.025


def test_real_time_factor_is_live(jazzy):
    # 1-RPR, built-in reference, 200 samples per sim second: /clock at 50 Hz paced at 0.25,
    # 100 Hz at 0.5 (a rate ros2 topic hz, a Python subscriber, keeps up with when loaded)
    sim = jazzy.start("run", "rpr_flex_ros", "simulator_node", "--ros-args", "-p",
                      "manipulator:=1rpr", "-p", "reference_source:=internal", "-p",
                      "publish_rate:=200.0", "-p", "real_time_factor:=0.25", "-p",
                      "duration:=0.0")
    sim.wait_for_line("publishing from t = 0")
    hz = jazzy.start("topic", "hz", "/clock", "--window", "100")
    # from the third report on (a full window, 2 s at 0.25), the first at the pace: a loaded
    # machine (other suites on its cores) may need a while to reach it; never: a failure
    before = paced_rate(hz, 50.0, RATE_TOLERANCE, first=2)
    done = jazzy.param("set", "/simulator_node", "real_time_factor", "0.5")
    assert "Set parameter successful" in done.stdout, done.stdout + done.stderr
    # ros2 topic hz reports once a second on its last 100 messages (1 s at 100 Hz): the
    # first report from 1 s after the set returned on has a window that starts after the
    # set, so the new pace held from within a second of it
    time.sleep(1.0)
    after = rate(hz, len(rates(hz)))
    assert after / before == pytest.approx(2.0, rel=RATE_TOLERANCE), (before, after)
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim)


def test_a_radius_change_blends_c2_and_an_unreachable_one_is_refused(jazzy, tmp_path):
    # In sim time, not wall time: the trajectory node is up and has sent its t = 0 preview
    # (to t = 50 ms) when the changes come; the simulator runs afterwards, unpaced, so what
    # is compared does not depend on how long a `ros2 param set` takes on a loaded machine.
    out = tmp_path / "probe.pkl"
    probe = jazzy.probe(out, f"{topics.REFERENCE_POSE.name}=0",
                        f"{topics.ACTUATOR_COMMAND.name}=0")
    traj = jazzy.start("run", "rpr_flex_ros", "trajectory_node", "--ros-args", "-p",
                       "manipulator:=1rpr", "-p", "wait_for_subscribers:=1")
    traj.wait_for_line("previews of")
    refused = jazzy.param("set", "/trajectory_node", "radius", "0.3")
    assert re.search(r"Setting parameter failed: refused, the trajectory is unchanged: "
                     r"trajectory leaves the workspace: chain 1", refused.stderr), refused
    assert "Double value is: 0.03" in jazzy.param("get", "/trajectory_node", "radius").stdout
    done = jazzy.param("set", "/trajectory_node", "radius", "0.02")
    assert "Set parameter successful" in done.stdout, done.stdout + done.stderr
    start = float(traj.wait_for_line(r"blend from t = ([0-9.e-]+) s over 0.05 s").group(1))
    assert start == 0.05  # the end of the preview already sent (51 points at 1 kHz)
    sim = jazzy.start("run", "rpr_flex_ros", "simulator_node", "--ros-args", "-p",
                      "manipulator:=1rpr", "-p", "duration:=0.3", "-p", "real_time_factor:=0.0")
    assert_clean_exit(sim, timeout=TIMEOUT)
    for proc in (traj, probe):
        proc.signal(signal.SIGINT)
        assert_clean_exit(proc)
    got, _ = read_probe(out)
    # Everything the trajectory node sent is the model's plan with the one accepted change
    # (the refused one moved nothing), and that plan is C2 (test_trajectory_blend.py); the
    # t = 0 preview, sent before the change, is on it too: it stayed valid.
    plan = Plan(params.load("1rpr")).changed(start, 0.05, radius=0.02)
    refs = got[topics.REFERENCE_POSE.name]
    t = np.array([stamp_ns(r) for r in refs]) / messages.NS
    xy = np.array([[r.pose.position.x, r.pose.position.y] for r in refs])
    assert len(t) == 301 and t[-1] == pytest.approx(0.3)
    assert np.abs(xy - plan.reference(t).pos[:, :2]).max() < 1e-12  # rounding of the stamps
    # after the blend: the new circle, R = 20 mm about Eq 22's (-R, 0)
    late = t > plan.settled
    assert np.abs(np.hypot(*(xy[late] - (-0.02, 0.0)).T) - 0.02).max() < 1e-12
    for cmd in got[topics.ACTUATOR_COMMAND.name]:
        times, *have = messages.command_samples(cmd)
        for h, want in zip(have, plan.driving(times / messages.NS)):
            assert np.abs(h - want).max() <= 1e-12 * max(1.0, np.abs(want).max())


def test_ros2_param_describes_ranges_from_the_model_and_refuses_fixed_ones(jazzy):
    traj = jazzy.start("run", "rpr_flex_ros", "trajectory_node", "--ros-args", "-p",
                       "manipulator:=1rpr")
    sim = jazzy.start("run", "rpr_flex_ros", "simulator_node", "--ros-args", "-p",
                      "manipulator:=1rpr", "-p", "duration:=0.0")  # runs until stopped
    sim.wait_for_line("publishing from t = 0")
    described = jazzy.param("describe", "/trajectory_node", "radius", "orientation").stdout
    meta = {f.name: f.metadata for f in dataclasses.fields(params.Trajectory)}
    radius, orientation = described.split("Parameter name: orientation")
    assert f"Min value: {meta['radius']['lo']}" in radius
    assert f"Max value: {meta['radius']['hi']}" in radius  # the model's range
    assert "Live" in radius and "[m]" in radius
    assert f"Min value: {meta['orientation']['lo']}" in orientation
    assert f"Max value: {meta['orientation']['hi']}" in orientation
    modes = jazzy.param("describe", "/simulator_node", "modes").stdout
    lo, hi = (params.ModelOptions.__dataclass_fields__["modes"].metadata[k] for k in ("lo", "hi"))
    assert f"Min value: {lo}" in modes and f"Max value: {hi}" in modes, modes
    # the default is the manipulator file's, not restated by the node
    assert f"Integer value is: {params.load('1rpr').model.modes}" in \
        jazzy.param("get", "/simulator_node", "modes").stdout
    refused = jazzy.param("set", "/trajectory_node", "publish_rate", "500.0")
    assert ("Setting parameter failed: publish_rate cannot change while trajectory_node "
            "runs: the sample times t_k = k / publish_rate are fixed for the run") \
        in refused.stderr, refused
    refused = jazzy.param("set", "/simulator_node", "modes", "2")
    assert "modes cannot change while simulator_node runs: the simulated model is built " \
        "from it at start" in refused.stderr, refused
    for proc in (traj, sim):
        proc.signal(signal.SIGINT)
        assert_clean_exit(proc)


def test_the_launch_records_a_live_change_in_the_bag(jazzy, tmp_path):
    bag_path = tmp_path / "run.mcap"
    launch = jazzy.start(*LAUNCH, "manipulator:=1rpr", "duration:=0.0",
                         "real_time_factor:=0.25", "record:=true", f"output:={bag_path}")
    launch.wait_for_line("publishing from t = 0")
    done = jazzy.param("set", "/trajectory_node", "radius", "0.025")
    assert "Set parameter successful" in done.stdout, done.stdout + done.stderr
    launch.wait_for_line("trajectory change radius = 0.025")
    launch.signal(signal.SIGINT)  # Ctrl-C: every node stops cleanly, the bag is finished
    assert_clean_exit(launch, timeout=TIMEOUT)
    with Bag(bag_path) as bag:
        clock = [stamp_ns(msg) for _, msg in bag.decoded([topics.CLOCK.name])]
        events = [msg for _, msg in bag.decoded([topics.PARAMETER_EVENTS.name])]
    assert clock[:3] == [messages.sample_ns(k, 1000.0) for k in range(3)]  # from t = 0
    changed = [(e.node, p.name, p.value.double_value) for e in events
               for p in e.changed_parameters]
    assert ("/trajectory_node", "radius", 0.025) in changed


def test_ros2_action_send_goal_simulate_steps_works_as_docs_ros_says(jazzy):
    # the line of docs/ros.md, on a paused simulator (simulation_interfaces: the Jazzy tools')
    sim = jazzy.start("run", "rpr_flex_ros", "simulator_node", "--ros-args", "-p",
                      "manipulator:=1rpr", "-p", "duration:=0.0", "-p",
                      "reference_source:=internal", "-p", "start_paused:=true")
    sim.wait_for_line("services: simulation_interfaces")
    sim.wait_for_line("simulation paused")
    done = jazzy.ros2("action", "send_goal", "--feedback", "/simulator_node/simulate_steps",
                      "simulation_interfaces/action/SimulateSteps", "{steps: 500}")
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    assert "Goal accepted" in out and "Goal finished with status: SUCCEEDED" in out, out
    remaining = [int(v) for v in re.findall(r"remaining_steps: (\d+)", out)]
    assert remaining and remaining == sorted(remaining, reverse=True) and min(remaining) < 500
    assert re.search(r"result:\s+result: 1\b", out), out  # RESULT_OK
    # 500 samples at 1 kHz: the paused simulation now stands at t = 0.5 s (/diagnostics,
    # 1 Hz of wall time, says so; /clock stands still while paused)
    diag = jazzy.ros2("topic", "echo", "--once", "--no-daemon", "/diagnostics").stdout
    assert re.search(r"key: sim_time_s\s+value: '?0\.500000'?", diag), diag
    assert re.search(r"key: samples_published\s+value: '?501'?", diag), diag
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim, timeout=TIMEOUT)
