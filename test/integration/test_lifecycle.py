"""Start order, Ctrl-C / SIGTERM, and faults: exit codes and the one error line."""
from __future__ import annotations

import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.nodes import messages

from .harness import assert_clean_exit, read_probe, stamp_ns

EXIT_ERROR = 2


def error_lines(proc) -> list[str]:
    return [line for line in proc.lines if "[ERROR]" in line]


def test_simulator_started_first_waits_for_the_trajectory_node(launch):
    sim = launch("simulator_node", manipulator="1rpr", duration=0.05, real_time_factor=0.0)
    sim.wait_for_line(r"waiting for 1 subscriber\(s\) of /clock")
    traj = launch("trajectory_node", manipulator="1rpr")
    assert_clean_exit(sim)
    assert "stopped at t = 0.05 s after 51 samples" in sim.stderr
    traj.signal(signal.SIGTERM)
    assert_clean_exit(traj)


def test_a_trajectory_node_left_by_an_earlier_run_restarts_its_preview(launch):
    # The second simulator starts at t = 0 while the trajectory node's clock is at 0.03 s.
    traj = launch("trajectory_node", manipulator="1rpr")
    for _ in range(2):
        sim = launch("simulator_node", manipulator="1rpr", duration=0.03, real_time_factor=0.0)
        assert_clean_exit(sim)
    traj.signal()
    assert_clean_exit(traj)


def test_a_next_simulator_waiting_before_t0_is_not_taken_for_a_stalled_one(launch, tmp_path):
    # The first run ends; the next simulator is up at once but waits for a subscriber for
    # longer than peer_timeout. The trajectory node counted that wait from the first run's
    # last /clock and exited 2 ("/clock silent ... while its publisher is still there"): the
    # rare failure of the test above, made certain here.
    # peer_timeout well above the next simulator's start-up (so it is up when the old count
    # expires), and waited out
    traj = launch("trajectory_node", manipulator="1rpr", peer_timeout=8.0)
    first = launch("simulator_node", manipulator="1rpr", duration=0.03, real_time_factor=0.0)
    assert_clean_exit(first)
    second = launch("simulator_node", manipulator="1rpr", duration=0.03, real_time_factor=0.0,
                    wait_for_subscribers=1)
    second.wait_for_line("waiting for 1 subscriber")
    time.sleep(9.0)  # more than peer_timeout since the first run's last /clock
    assert traj.popen.poll() is None, traj.stderr
    probe = launch("probe", str(tmp_path / "probe.pkl"), f"{topics.PLATFORM_POSE.name}=31")
    assert_clean_exit(second)
    assert_clean_exit(probe)
    traj.signal()
    assert_clean_exit(traj)


def test_trajectory_node_holds_the_run_until_its_reference_is_heard(launch, tmp_path):
    # A subscriber matched late would miss the first reference samples of an unpaced run
    # (the simulator's own gate says nothing about the trajectory node's publisher). With
    # the trajectory node's wait_for_subscribers the simulator cannot pass t = 0 before the
    # probe is matched, so the probe hears every sample from t = 0, each once.
    out = tmp_path / "probe.pkl"
    traj = launch("trajectory_node", manipulator="1rpr", wait_for_subscribers=1)
    sim = launch("simulator_node", manipulator="1rpr", duration=0.05, real_time_factor=0.0)
    sim.wait_for_line(r"waiting for /rpr/actuator_command to reach t = 0 s")
    probe = launch("probe", str(out), f"{topics.REFERENCE_POSE.name}=0")
    assert_clean_exit(sim)
    traj.signal()
    assert_clean_exit(traj)  # after its last reference was acknowledged
    probe.signal()
    assert_clean_exit(probe)
    got, _ = read_probe(out)
    assert [stamp_ns(m) for m in got[topics.REFERENCE_POSE.name]] == \
        [messages.sample_ns(k, 1000.0) for k in range(51)]


def _stop_flag_up(pid: int, exe: str) -> bool:
    """The process runs exe (exec done) and catches SIGTERM: nodes.stop.Stop is installed
    (Python itself catches only SIGINT)."""
    proc = Path(f"/proc/{pid}")
    caught = next(int(line.split()[1], 16) for line in (proc / "status").read_text().splitlines()
                  if line.startswith("SigCgt:"))
    return exe in (proc / "cmdline").read_bytes().decode() and bool(caught >> (signal.SIGTERM - 1) & 1)


def _freeze(pid: int) -> None:
    """SIGSTOP, returning once the kernel reports the process stopped (state T; Z or X:
    it exited, which the caller's poll() reports)."""
    os.kill(pid, signal.SIGSTOP)
    while Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] not in "TtZX":
        time.sleep(0.0001)


@pytest.mark.parametrize("exe", ["simulator_node", "trajectory_node", "recorder_node"])
def test_ctrl_c_during_start_up_exits_cleanly(launch, tmp_path, exe):
    # The stop flag must be up before rclpy is even loaded (~0.4 s of imports), so that a
    # Ctrl-C at any time of start-up exits 0 without a KeyboardInterrupt traceback.
    proc = launch(exe, output=str(tmp_path / "run.mcap")) if exe == "recorder_node" \
        else launch(exe)
    # Observed on a frozen process (SIGSTOP), so what is seen is still true when SIGINT
    # arrives: without the freeze a loaded machine could let the node run on into rclpy
    # between the look and the signal. Stepped until the flag is up.
    pid = proc.popen.pid
    while True:
        _freeze(pid)
        if _stop_flag_up(pid, exe):
            break
        os.kill(pid, signal.SIGCONT)
        assert proc.popen.poll() is None, proc.stderr
        time.sleep(0.0002)
    rclpy_loaded = "_rclpy_pybind11" in Path(f"/proc/{pid}/maps").read_text()
    proc.signal(signal.SIGINT)
    os.kill(pid, signal.SIGCONT)
    assert_clean_exit(proc)
    assert not rclpy_loaded
    assert not (tmp_path / "run.mcap").exists()  # stopped before it started


def test_ctrl_c_stops_a_running_simulator_cleanly(launch, tmp_path):
    # Internal reference, paced, until stopped: SIGINT mid-run ends it with exit 0, and what
    # it published up to then is the model's run (start of the same trajectory, to 1e-9 m).
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.PLATFORM_POSE.name}=0")
    sim = launch("simulator_node", manipulator="1rpr", reference_source="internal",
                 real_time_factor=1.0, wait_for_subscribers=1)
    probe.wait_for_line(f"probe: 100 messages on {topics.PLATFORM_POSE.name}")
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim)
    stopped = re.search(r"stopped at t = ([0-9.e-]+) s after (\d+) samples", sim.stderr)
    assert stopped, sim.stderr
    probe.signal(signal.SIGTERM)
    assert_clean_exit(probe, timeout=20)
    got, _ = read_probe(out)
    poses = got[topics.PLATFORM_POSE.name]
    assert len(poses) == int(stopped.group(2))  # all it published, up to the stop
    assert [stamp_ns(p) for p in poses] == [k * 1_000_000 for k in range(len(poses))]
    offline = solver.simulate(params.load("1rpr"), (len(poses) - 1) / 1000.0, 1000.0)
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
    assert np.max(np.hypot(*(xy - offline.pose[:, :2]).T)) < 1e-9


def test_trajectory_outside_the_workspace_names_the_chain(launch):
    # R = 0.3 m asks rho_1 beyond its stroke l = 0.2 m: refused before anything is sent.
    traj = launch("trajectory_node", manipulator="3rpr", radius=0.3)
    assert_clean_exit(traj, EXIT_ERROR)
    (line,) = error_lines(traj)
    assert "leaves the workspace: chain" in line and "stroke limit" in line


def test_parameters_out_of_range_are_rejected_by_name(launch):
    cases = [("publish_rate", "-5.0", "1..100000 Hz"), ("modes", "9", "0..6"),
             ("reference_source", "bogus", "one of topic, internal"),
             ("duration", "1", "a double")]
    procs = [(launch("simulator_node", **{name: value}), name, hint)
             for name, value, hint in cases]
    for proc, name, hint in procs:
        assert_clean_exit(proc, EXIT_ERROR)
        (line,) = error_lines(proc)
        assert f"parameter {name}" in line and hint in line, line


def test_unknown_manipulator_and_bad_override_are_rejected(launch):
    bad = [launch("simulator_node", manipulator="4rpr"),
           launch("simulator_node", overrides=["link.length=-1.0"])]
    for proc, text in zip(bad, ("manipulator '4rpr'", "link.length = -1.0 m is out of range")):
        assert_clean_exit(proc, EXIT_ERROR)
        (line,) = error_lines(proc)
        assert text in line, line


def test_integration_failure_exits_non_zero_with_time_and_cause(launch, tmp_path):
    # A closure bound no step can meet makes the first step fail: one error line with the
    # cause and the time, exit 2, and only the finite initial sample was published.
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.PLATFORM_POSE.name}=0",
                   f"{topics.JOINT_STATES.name}=0")
    sim = launch("simulator_node", overrides=["solver.max_constraint_residual=1e-300"],
                 manipulator="1rpr", reference_source="internal", wait_for_subscribers=1)
    assert_clean_exit(sim, EXIT_ERROR)
    (line,) = error_lines(sim)
    assert "integration stopped after t = " in line and "closure residual" in line, line
    probe.signal(signal.SIGTERM)
    assert_clean_exit(probe, timeout=20)
    got, _ = read_probe(out)
    js = got[topics.JOINT_STATES.name]
    assert [stamp_ns(p) for p in got[topics.PLATFORM_POSE.name]] == [0]
    assert all(np.all(np.isfinite(j.position + j.velocity + j.effort)) for j in js)
