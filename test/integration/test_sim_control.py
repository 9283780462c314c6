"""Pause, step, reset and diagnostics of the simulator through its services, real processes.

The std_srvs services (~/pause, ~/step, ~/reset) in the project venv; ROS 2 Simulation
Interfaces in a Jazzy venv (test_sim_interfaces.py). A paused simulation publishes nothing
new; a step is one sample, equal to the unpaused run's (the kernel steps the same grid
whether asked sample by sample or in one go: solver.Simulation is bit-identical to
solver.simulate), and a reset starts the same run again from t = 0.
"""
from __future__ import annotations

import signal

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.model.layout import Layout

from .harness import assert_clean_exit, positions, read_probe, results, runs, stamp_ns

RATE = 1000.0
QUIET = 1.0   # s of wall time a paused simulation is watched for a /clock sample


@pytest.fixture(scope="module")
def offline():
    """The 1-RPR's unpaused run on the node's grid: /rpr/joint_states positions, 0.1 s."""
    res = solver.simulate(params.load("1rpr"), 0.1, RATE)
    return res.x[:, list(Layout(res.manipulator.n, res.manipulator.r).joints)]


def test_pause_step_reset_with_std_srvs(launch, tmp_path, offline):
    # Started paused: sample 0 only, and no /clock for QUIET s; ~/step with step_count 10
    # gives exactly 10 samples, then nothing after t = 10 ms (the step's own may still be
    # arriving); ~/reset and play: t = 0 and the whole
    # 0.1 s run, the same samples as an unpaused run.
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}=0",
                   f"{topics.PLATFORM_POSE.name}=0")
    sim = launch("simulator_node", manipulator="1rpr", reference_source="internal",
                 duration=0.1, real_time_factor=0.0, start_paused="true", step_count=10,
                 wait_for_subscribers=1)
    client = launch("control", f"quiet:{QUIET}", "step", f"quiet:{QUIET}:{10 * 1_000_000}",
                    "reset", "play")
    client.wait_for_line("control: done")
    assert_clean_exit(sim)
    probe.signal(signal.SIGTERM)
    assert_clean_exit(probe, timeout=20)
    got = results(client)
    assert [r["clock_messages"] for r in got["quiet"]] == [0, 0]
    assert got["step"][0]["success"] and got["reset"][0]["success"], got
    assert got["play"][0]["success"], got
    js, _ = read_probe(out)
    first, second = runs(js[topics.JOINT_STATES.name])
    assert [stamp_ns(m) for m in first] == [k * 1_000_000 for k in range(11)]
    assert [stamp_ns(m) for m in second] == [k * 1_000_000 for k in range(101)]
    np.testing.assert_array_equal(positions(first), offline[:11])
    np.testing.assert_array_equal(positions(second), offline)


@pytest.mark.parametrize("steps", [10, 40])
def test_reset_of_a_topic_driven_run_restarts_the_trajectory_node(launch, tmp_path, offline,
                                                                   steps):
    # A reset from t > 0 drops the preview the simulator holds; the trajectory node sees the
    # clock go back and sends the preview and the references from t = 0 again, whether its
    # last preview began at 0 (10 steps: still the first, 50 ms horizon) or later (40 steps:
    # the next one went out at 25 ms). The run after the reset equals the built-in one (to
    # the rounding of the preview's interpolation, as the pipeline test: 1e-9) and its
    # references restart at 0.
    out = tmp_path / "probe.pkl"
    traj = launch("trajectory_node", manipulator="1rpr")
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}=0",
                   f"{topics.REFERENCE_POSE.name}=0", f"{topics.PLATFORM_POSE.name}=0")
    sim = launch("simulator_node", manipulator="1rpr", duration=0.1, real_time_factor=0.0,
                 start_paused="true", step_count=steps, wait_for_subscribers=1)
    client = launch("control", "step", "reset", "play")
    try:
        client.wait_for_line("control: done")
    except AssertionError as exc:  # seen once in three whole-suite runs: say what each did
        raise AssertionError(f"{exc}\nsimulator:\n{sim.stderr}\ntrajectory node:\n"
                             f"{traj.stderr}") from None
    assert_clean_exit(sim)
    for proc in (traj, probe):
        proc.signal(signal.SIGTERM)
        assert_clean_exit(proc, timeout=20)
    got = results(client)
    assert all(got[op][0]["success"] for op in ("step", "reset", "play")), got
    msgs, _ = read_probe(out)
    first, second = runs(msgs[topics.JOINT_STATES.name])
    assert len(first) == steps + 1 and len(second) == 101
    assert np.max(np.abs(positions(second) - offline)) < 1e-9
    refs = runs(msgs[topics.REFERENCE_POSE.name])
    assert [len(r) for r in refs] == [steps + 1, 101]
    assert stamp_ns(refs[1][0]) == 0


def test_diagnostics_warn_below_the_target_real_time_factor(launch):
    # real_time_factor 1000 (the top of its range) is far beyond what the 3-RPR reaches on
    # any machine (about 1-3 here): the 1 Hz status goes WARN and says why, with the figures.
    sim = launch("simulator_node", manipulator="3rpr", reference_source="internal",
                 real_time_factor=1000.0)
    client = launch("control", "diagnostics:WARN")
    client.wait_for_line("control: done")
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim)
    (warn,) = results(client)["diagnostics"]
    assert "below the target 1000" in warn["message"]
    values = warn["values"]
    assert values["state"] == "playing"
    assert 0.0 < float(values["real_time_factor"]) < 0.95 * 1000.0
    assert float(values["cpu_time_per_step_s"]) > 0.0
    # the run aborts above the file's solver.max_constraint_residual (1e-9 m)
    assert 0.0 <= float(values["closure_residual_m"]) <= 1e-9
    assert int(values["samples_published"]) > 0


def test_diagnostics_ok_while_paused(launch):
    sim = launch("simulator_node", manipulator="1rpr", reference_source="internal",
                 start_paused="true")
    client = launch("control", "diagnostics:OK")
    client.wait_for_line("control: done")
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim)
    (ok,) = results(client)["diagnostics"]
    assert ok["values"]["state"] == "paused" and ok["values"]["real_time_factor"] == "n/a"
