"""A node survives its peers and its neighbours (issue 11, class 4): a dead or stalled peer
ends the run with exit 2 naming the silent topic after peer_timeout; the launcher names the
process that died and how; two pipelines on one domain never mix."""
from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.model import params, solver

from .harness import assert_clean_exit, read_probe, stamp_ns

EXIT_ERROR = 2
RATE = 1000.0
PEER_TIMEOUT = 1.0  # s: short, so the tests end soon; a kill is noticed after it
AGREE = 1e-9        # m: a topic-driven run equals the built-in one to rounding (README)


def error_lines(proc) -> list[str]:
    return [line for line in proc.lines if "[ERROR]" in line]


def children(pid: int) -> dict[str, int]:
    """{'trajectory': pid, 'simulator': pid} of a launcher's node processes."""
    out = {}
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        argv = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
        if b"rpr_flex_ros.nodes.start" in argv:
            out[argv[argv.index(b"rpr_flex_ros.nodes.start") + 1].decode()] = int(child)
    return out


def platform_poses(path) -> np.ndarray:
    """(stamp ns, x, y) of every /rpr/platform_pose the probe heard."""
    got, _ = read_probe(path)
    return np.array([(stamp_ns(m), m.pose.position.x, m.pose.position.y)
                     for m in got[topics.PLATFORM_POSE.name]])


def assert_matches_offline(poses: np.ndarray, manipulator: str, duration: float) -> None:
    """Every sample heard equals the model's own run of manipulator on the same grid."""
    res = solver.simulate(params.load(manipulator), duration, RATE)
    k = np.rint(poses[:, 0] * RATE / 1e9).astype(int)
    assert len(k) == round(duration * RATE) + 1 and (k == np.arange(len(k))).all()
    np.testing.assert_allclose(poses[:, 1:], res.pose[k, :2], rtol=0, atol=AGREE)


def test_simulator_exits_2_naming_the_topic_when_the_trajectory_node_dies(launch):
    traj = launch("trajectory_node", manipulator="1rpr")
    sim = launch("simulator_node", manipulator="1rpr", real_time_factor=1.0,
                 peer_timeout=PEER_TIMEOUT)
    sim.wait_for_line("publishing from t = 0")
    traj.signal(signal.SIGKILL)
    assert_clean_exit(sim, EXIT_ERROR)
    [line] = error_lines(sim)
    assert f"/rpr/actuator_command silent for {PEER_TIMEOUT:g} s (peer_timeout)" in line


def test_trajectory_node_exits_2_when_the_clock_stalls_and_waits_when_it_ends(launch):
    traj = launch("trajectory_node", manipulator="1rpr", peer_timeout=PEER_TIMEOUT)
    # a run that ends cleanly: its simulator leaves the graph, the node waits for the next
    sim = launch("simulator_node", manipulator="1rpr", duration=0.03, real_time_factor=0.0)
    assert_clean_exit(sim)
    traj.wait_for_line(r"the simulator left at t = 0.03 s; waiting for the next run")
    # a simulator that stalls (SIGSTOP: its publisher stays in the graph, as after a kill
    # within the DDS lease): the node exits 2 naming /clock
    sim = launch("simulator_node", manipulator="1rpr", real_time_factor=1.0)
    sim.wait_for_line("publishing from t = 0")
    sim.signal(signal.SIGSTOP)
    try:
        assert_clean_exit(traj, EXIT_ERROR)
    finally:
        sim.signal(signal.SIGCONT)
    [line] = error_lines(traj)
    assert f"/clock silent for {PEER_TIMEOUT:g} s (peer_timeout)" in line
    assert "publisher is still there" in line


def test_launcher_names_the_node_that_died_and_exits_non_zero(launch):
    pipe = launch("launcher", "-m", "1rpr", duration=0.0, real_time_factor=1.0)
    pipe.wait_for_line("publishing from t = 0")
    os.kill(children(pipe.popen.pid)["trajectory"], signal.SIGKILL)
    assert_clean_exit(pipe, 128 + signal.SIGKILL)
    assert any("[ERROR] [launcher]: trajectory_node was killed by SIGKILL" in line
               for line in pipe.lines), pipe.stderr


def test_a_stray_trajectory_node_does_not_change_a_launched_run(launch, tmp_path):
    out = tmp_path / "probe.pkl"
    stray = launch("trajectory_node", frequency=5.0)  # the default 3-RPR, no namespace
    stray.wait_for_line("circle R = ")
    probe = launch("probe", str(out), f"{topics.PLATFORM_POSE.name}=51",
                   f"{topics.REFERENCE_POSE.name}=0", "--ros-args", "-r", "__ns:=/run_a")
    pipe = launch("launcher", "-m", "1rpr", "--namespace", "/run_a", duration=0.05,
                  real_time_factor=0.0, wait_for_subscribers=1)
    assert_clean_exit(pipe)
    assert_clean_exit(probe)
    assert_matches_offline(platform_poses(out), "1rpr", 0.05)
    stray.signal()
    assert_clean_exit(stray)


def test_a_1rpr_and_a_3rpr_launcher_side_by_side_both_complete_unmixed(launch, tmp_path):
    # Default namespaces (one per launcher, named in its first line); each run waits for a
    # probe in its namespace and must equal the model's own run of its manipulator.
    runs = {}
    for m in ("1rpr", "3rpr"):
        pipe = launch("launcher", "-m", m, duration=0.05, real_time_factor=0.0,
                      wait_for_subscribers=1)
        ns = pipe.wait_for_line(r"pipeline in namespace (/rpr_\d+)").group(1)
        probe = launch("probe", str(tmp_path / f"{m}.pkl"), f"{topics.PLATFORM_POSE.name}=51",
                       f"{topics.REFERENCE_POSE.name}=0", "--ros-args", "-r", f"__ns:={ns}")
        runs[m] = pipe, probe
    for m, (pipe, probe) in runs.items():
        assert_clean_exit(pipe)
        assert "stopped at t = 0.05 s after 51 samples" in pipe.stderr
        assert_clean_exit(probe)
        assert_matches_offline(platform_poses(tmp_path / f"{m}.pkl"), m, 0.05)


def test_simulator_refuses_a_foreign_and_a_second_trajectory_publisher(launch, tmp_path):
    # one namespace, no launcher: the identity in the preview keeps the run to its own peer;
    # the other two publishers have node names of their own (one of the same name would
    # refuse to start: nodes/claim.py), so it is the simulator that refuses them
    out = tmp_path / "probe.pkl"
    foreign = launch("trajectory_node", "--ros-args", "-r", "__node:=foreign",
                     frequency=5.0)  # a 3-RPR circle, latched first
    foreign.wait_for_line("circle R = ")
    probe = launch("probe", str(out), f"{topics.PLATFORM_POSE.name}=0")
    sim = launch("simulator_node", manipulator="1rpr", real_time_factor=1.0,
                 wait_for_subscribers=1, peer_timeout=60.0)  # the refused one is silent
    sim.wait_for_line(r"refusing /rpr/actuator_command for another manipulator")
    traj = launch("trajectory_node", manipulator="1rpr")
    sim.wait_for_line("publishing from t = 0")
    second = launch("trajectory_node", "--ros-args", "-r", "__node:=second",
                    manipulator="1rpr", frequency=5.0)
    sim.wait_for_line(r"refusing /rpr/actuator_command from a second trajectory publisher")
    sim.signal()
    assert_clean_exit(sim)
    probe.signal()
    assert_clean_exit(probe)
    for node in (foreign, traj, second):
        node.signal()
        assert_clean_exit(node)
    poses = platform_poses(out)
    duration = (len(poses) - 1) / RATE
    assert_matches_offline(poses, "1rpr", duration)


def test_readme_recorder_example_without_the_reference_ends_with_a_hint(launch, tmp_path):
    # The trajectory node waits for a /rpr/reference_pose subscriber the recorder never makes:
    # the simulator, waiting on its first preview, exits 2 after peer_timeout naming it, and
    # the trajectory node says, repeatedly, what it waits for.
    rec = launch("recorder_node", "--ros-args", "-r", "__ns:=/run_b", "-p",
                 f"output:={tmp_path / 'run.mcap'}", "-p", "topics:=[/run_b/clock,"
                 "/run_b/rpr/platform_pose]")
    pipe = launch("launcher", "-m", "1rpr", "--namespace", "/run_b", duration=0.05,
                  wait_for_subscribers=1, peer_timeout=PEER_TIMEOUT)
    assert_clean_exit(pipe, EXIT_ERROR)
    assert "waiting for 1 subscriber(s) of /run_b/rpr/reference_pose (have 0); the " \
        "simulator waits for this node's first /run_b/rpr/actuator_command" in pipe.stderr
    assert "/run_b/rpr/actuator_command silent for 1 s (peer_timeout)" in pipe.stderr
    assert "[ERROR] [launcher]: simulator_node exited 2" in pipe.stderr
    rec.signal()
    assert_clean_exit(rec)


@pytest.mark.parametrize("given, near", [("real_time_factr", "real_time_factor"),
                                         ("durration", "duration")])
def test_a_misspelt_parameter_is_named_with_the_nearest_one(launch, given, near):
    sim = launch("simulator_node", "--ros-args", "-p", f"{given}:=2.0", "-p", "radius:=0.02",
                 "-p", "duration:=0.01", "-p", "reference_source:=internal", "-p",
                 "real_time_factor:=0.0")
    assert_clean_exit(sim)
    warnings = [line for line in sim.lines if "unknown parameter" in line]
    # radius is the trajectory node's (one parameter file serves both): no warning for it
    assert len(warnings) == 1, sim.stderr
    assert f"unknown parameter '{given}' ignored" in warnings[0]
    assert f"did you mean '{near}'?" in warnings[0]
