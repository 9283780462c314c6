"""Test plugins (test/control_plugins) in simulator_node's own loop (parameter controller),
real processes. A hostile one, with a recorder and a trajectory node: one error line, exit 2,
no traceback, and the bag readable (`rpr-flex bag check`: complete) with `analyze` covering
the run up to the fault sample. A plugin slower than its sample is said once, with how much,
and the achieved real-time factor is on /diagnostics. A stateful one is reset with the run."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.model.layout import Layout

from .harness import (BIN, ROOT, START_TIMEOUT, Launcher, assert_clean_exit, read_probe,
                      results, runs)

HOSTILE = ROOT / "test" / "control_plugins"
FAIR_S = 0.05  # s: the plugins answer zeros before this (gain fair_s), then misbehave
REST = "actuation.initial_state=rest"  # zero efforts hold the robot still: no stroke lost


@pytest.fixture
def spawn(tmp_path):
    """spawn(exe, *args, **params) on one domain, the hostile plugins on the Python path."""
    launcher = Launcher(tmp_path / "roslog")
    launcher.env["PYTHONPATH"] = os.pathsep.join([str(HOSTILE),
                                                  launcher.env.get("PYTHONPATH", "")])
    yield launcher.start
    launcher.close()


def recorded_run(spawn, tmp_path, law, code=2, **sim):
    """trajectory_node, recorder_node and simulator_node (controller law, fair for FAIR_S,
    from rest) until the simulator exits with code; the others stopped after. Returns the
    simulator's and the recorder's stderr and the bag."""
    bag = tmp_path / "run.mcap"
    common = {"manipulator": "3rpr", "overrides": [REST]}
    recorder = spawn("recorder_node", output=str(bag), sync="in-process", law=law,
                     gains=[f"fair_s={FAIR_S}"],
                     **{**common, "overrides": [REST, "actuation.mode=effort"]})
    trajectory = spawn("trajectory_node", wait_for_subscribers=1, **common)
    simulator = spawn("simulator_node", controller=law, duration=0.5, real_time_factor=0.0,
                      wait_for_subscribers=1, **{"gains.fair_s": FAIR_S}, **common, **sim)
    assert_clean_exit(simulator, code=code, timeout=START_TIMEOUT + 60)
    time.sleep(1.0)  # the trajectory node's last references reach the recorder
    for proc in (trajectory, recorder):
        proc.signal()
        assert_clean_exit(proc)
    return simulator.stderr, recorder.stderr, bag


def rpr_flex(*args) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "rpr-flex"), *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def assert_readable_to(bag, fault_s: float) -> None:
    """bag check: complete; analyze: one run whose whole window ends at the fault sample."""
    check = rpr_flex("bag", "check", bag)
    assert check.returncode == 0 and "complete" in check.stdout, check.stdout + check.stderr
    analyze = rpr_flex("analyze", bag, "--format", "json")
    assert analyze.returncode == 0, analyze.stderr
    (run,) = json.loads(analyze.stdout).values()
    whole = run["closed_loop"]["whole"]
    # samples 0..fault published (the fault is the update after the sample), none missing
    assert whole["window_s"] == pytest.approx(fault_s, abs=1e-9), whole
    assert whole["samples"] == round(fault_s * 1000) + 1 and run["samples_missing"] == 0, run
    assert run["actuation"]["sync"] == "in-process" and run["actuation"]["law"]


@pytest.mark.parametrize("law, line", [
    ("hostile:Raises", "controller hostile:Raises: update at t = 0.05 s raised "
                       "ZeroDivisionError: the plugin divided by zero"),
    ("hostile:ReturnsNan", "controller hostile:ReturnsNan: update at t = 0.05 s returned "
                           "rho_1 = nan: efforts must be finite"),
    ("hostile:WrongLength", "controller hostile:WrongLength: update at t = 0.05 s returned 2 "
                            "value(s) of shape (2,), expected 3 efforts (rho_1, theta_1, phi_p)"),
    ("hostile:NotNumbers", "controller hostile:NotNumbers: update at t = 0.05 s raised "
                           "ValueError: could not convert string to float: 'abc'"),
    ("hostile:Exits", "controller hostile:Exits: update at t = 0.05 s raised SystemExit: 0"),
])
def test_a_failing_update_ends_the_run_with_one_line_and_a_readable_bag(spawn, tmp_path, law,
                                                                        line):
    log, _, bag = recorded_run(spawn, tmp_path, law)
    errors = [e for e in log.splitlines() if "[ERROR]" in e]
    assert len(errors) == 1 and line in errors[0], log
    assert "Traceback" not in log
    assert_readable_to(bag, FAIR_S)


def test_an_update_that_never_returns_is_ended_by_the_watchdog(spawn, tmp_path):
    log, _, bag = recorded_run(spawn, tmp_path, "hostile:Hangs", update_timeout=1.0)
    errors = [e for e in log.splitlines() if "[ERROR]" in e]
    assert len(errors) == 1 and ("controller hostile:Hangs: update at t = 0.05 s has not "
                                 "returned after 1 s (update timeout)") in errors[0], log
    assert_readable_to(bag, FAIR_S)


def test_an_import_error_ends_the_simulator_with_one_line_and_a_readable_bag(spawn,
                                                                            tmp_path):
    # the recorder cannot import the plugin either: it records the gains it was given
    log, recorder_log, bag = recorded_run(spawn, tmp_path, "broken_import:Plugin")
    errors = [e for e in log.splitlines() if "[ERROR]" in e]
    assert len(errors) == 1 and ("controller broken_import:Plugin: import failed "
                                 "(ImportError: this module needs a driver that is not "
                                 "installed)") in errors[0], log
    assert "[ERROR]" not in recorder_log and "holds the gains given only" in recorder_log
    check = rpr_flex("bag", "check", bag)
    assert check.returncode == 0 and "complete" in check.stdout, check.stdout + check.stderr


@pytest.mark.parametrize("law, line", [
    ("broken_import:Plugin", "controller broken_import:Plugin: import failed (ImportError: "
                             "this module needs a driver that is not installed)"),
    ("hostile:NotAPlugin", "is not a subclass of rpr_flex_ros.control.plugin.Plugin"),
    ("hostile:BadConfigure", "controller hostile:BadConfigure: configure failed "
                             "(RuntimeError: no hardware here)"),
    ("no_such_module:Law", "controller no_such_module:Law: import failed "
                           "(ModuleNotFoundError: No module named 'no_such_module')"),
    ("lqr", "controller 'lqr' is not installed (installed: pd, tip"),
])
def test_a_plugin_that_cannot_start_ends_the_simulator_before_t0(spawn, line, law):
    sim = spawn("simulator_node", manipulator="3rpr", controller=law, duration=0.05)
    assert_clean_exit(sim, code=2)
    errors = [e for e in sim.stderr.splitlines() if "[ERROR]" in e]
    assert len(errors) == 1 and line in errors[0], sim.stderr
    assert "publishing from t = 0" not in sim.stderr


def test_a_gain_out_of_range_or_not_finite_is_refused_at_start(spawn):
    for value, why in ((-1.0, "parameter gains.kp_rho rejected"),
                       (float("nan"), "parameter gains.kp_rho rejected")):
        sim = spawn("simulator_node", manipulator="3rpr", controller="pd", duration=0.05,
                  **{"gains.kp_rho": value})
        assert_clean_exit(sim, code=2)
        errors = [e for e in sim.stderr.splitlines() if "[ERROR]" in e]
        assert len(errors) == 1 and why in errors[0], sim.stderr


def test_a_plugin_slower_than_its_sample_is_said_once_with_the_rtf_on_diagnostics(spawn):
    # 100 Hz, each update sleeps 2 sample periods: paced at real time the loop reaches ~0.5
    client = spawn("control", "diagnostics:WARN")
    sim = spawn("simulator_node", manipulator="3rpr", controller="hostile:Slow",
              publish_rate=100.0, duration=3.0, real_time_factor=1.0, overrides=[REST])
    assert_clean_exit(client, timeout=START_TIMEOUT + 60)
    assert_clean_exit(sim, timeout=START_TIMEOUT + 60)
    said = [e for e in sim.stderr.splitlines() if "cannot run in real time" in e]
    assert len(said) == 1, sim.stderr
    ratio = float(said[0].split(" times the ")[0].rsplit(" ", 1)[1])
    assert 1.9 < ratio < 10.0, said[0]  # 2 sample periods each, more on a loaded machine
    (status,) = results(client)["diagnostics"]
    values = status["values"]  # the loop cannot keep up: the achieved RTF beside the cause
    assert "below the target 1" in status["message"], status
    assert float(values["real_time_factor"]) < 0.75, values
    assert values["controller"] == "hostile:Slow (in process)", values
    assert float(values["controller_latency_median_ms"]) >= 19.0, values  # 2 x 10 ms asleep
    assert int(values["controller_deadline_misses"]) == int(values["controller_updates"]) > 0
    assert float(values["kernel_rhs_per_sample"]) > 0, values


def test_another_publisher_of_the_commands_ends_an_in_process_run(spawn):
    # its commands would not be applied, yet recorded beside the loop's: one line naming it
    commander = spawn("commander", "good=rho_1,theta_1,phi_p:0,0,0")
    commander.wait_for_line("commander: up")
    sim = spawn("simulator_node", manipulator="3rpr", controller="pd", duration=1.0,
              real_time_factor=0.0)
    assert_clean_exit(sim, code=2)
    errors = [e for e in sim.stderr.splitlines() if "[ERROR]" in e]
    assert len(errors) == 1 and ("/commander publish(es) /rpr/effort_command, which "
                                 "controller pd drives in this node's loop") in errors[0], \
        sim.stderr


def test_a_reset_resets_the_plugin_and_the_run_is_the_offline_one_again(spawn, tmp_path):
    """Paused, 10 steps, reset, play: a plugin with a run state of its own (hostile:Counts)
    starts again from it, so the run after the reset is the offline loop, and its first
    samples are those before the reset, field for field."""
    steps, duration = 10, 0.03
    samples = round(duration * 1000) + 1
    out = tmp_path / "probe.pkl"
    probe = spawn("probe", str(out), f"{topics.JOINT_STATES.name}=0",
                  f"{topics.PLATFORM_POSE.name}=0")
    sim = spawn("simulator_node", manipulator="3rpr", controller="hostile:Counts",
                duration=duration, start_paused=True, step_count=steps, real_time_factor=0.0,
                wait_for_subscribers=1, overrides=[REST])
    sim.wait_for_line("simulation paused")
    client = spawn("control", "step", "reset", "play")
    assert_clean_exit(sim)
    assert_clean_exit(client)
    probe.signal()
    assert_clean_exit(probe, timeout=20)
    before, after = runs(read_probe(out)[0][topics.JOINT_STATES.name])
    assert len(before) == steps + 1 and len(after) == samples
    assert after[:steps + 1] == before
    sys.path.insert(0, str(HOSTILE))
    try:
        m = params.load("3rpr", {"actuation.mode": "effort", "actuation.initial_state": "rest"})
        offline = closed_loop(m, "hostile:Counts", duration, 1000.0)
    finally:
        sys.path.remove(str(HOSTILE))
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in after])
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])
    assert effort[-1, 0] == pytest.approx(1e-3 * (samples - 1))  # N: it counted from 0 again
