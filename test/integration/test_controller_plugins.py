"""controller_node with controller plugins and foreign peers, real processes: the example
package's plugin by name and by module:Class (lockstep = offline, bit for bit), hostile
plugins (one line, exit 2, no traceback), hostile messages on the control topics (ignored
with one line, the node keeps running), and a stop while a plugin is in a long update
(exit 0)."""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.nodes import messages
from rpr_flex_ros.nodes.preview import identity

from .harness import ROOT, Launcher, Proc, assert_clean_exit, read_probe

RATE, DURATION = 1000.0, 0.05
SAMPLES = round(RATE * DURATION) + 1
HOSTILE = ROOT / "test" / "control_plugins"
EXAMPLE = ROOT / "examples" / "rpr_hold_controller"
FOREIGN = ROOT / "test" / "integration" / "foreign.py"


@pytest.fixture(scope="module")
def example_path(tmp_path_factory):
    """The example package installed onto a temporary path (pip --target, from a copy:
    the source folder stays clean), as a third party's package would be."""
    source, target = tmp_path_factory.mktemp("src") / "pkg", tmp_path_factory.mktemp("site")
    shutil.copytree(EXAMPLE, source)
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--disable-pip-version-check", "--target", str(target), str(source)],
                   check=True, capture_output=True, timeout=600)
    return target


@pytest.fixture
def ros(tmp_path, example_path):
    """start(exe, *args, **params) on one domain, with the hostile plugins and the
    installed example package on the processes' Python path."""
    launcher = Launcher(tmp_path / "roslog")
    launcher.env["PYTHONPATH"] = os.pathsep.join(
        [str(HOSTILE), str(example_path), launcher.env.get("PYTHONPATH", "")])

    def start(exe, *extra, **values):
        if exe == "foreign":
            proc = Proc([sys.executable, str(FOREIGN), *extra], launcher.env)
            launcher.procs.append(proc)
            return proc
        return launcher.start(exe, *extra, **values)
    yield start
    launcher.close()


def lockstep(ros, tmp_path, law, overrides=(), duration=DURATION, **extra):
    """A lockstep run of simulator_node with controller_node running `law`: the probe's
    /rpr/joint_states, the controller's stderr."""
    samples = round(RATE * duration) + 1
    out = tmp_path / f"probe_{abs(hash(law))}.pkl"
    probe = ros("probe", str(out), f"{topics.JOINT_STATES.name}={samples}",
                f"{topics.PLATFORM_POSE.name}={samples}")
    over = {"overrides": list(overrides)} if overrides else {}
    ctrl = ros("controller_node", manipulator="3rpr", law=law, **over, **extra)
    sim = ros("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
              duration=duration, wait_for_subscribers=1, **over)
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=20)
    ctrl.signal()
    assert_clean_exit(ctrl)
    return read_probe(out)[0][topics.JOINT_STATES.name], ctrl.stderr


def offline_hold(example_path, law: str):
    """(manipulator, offline closed loop) of the example's Hold on the 3-RPR in effort mode
    at kp = 1e4, the example package importable from its source folder."""
    sys.path.insert(0, str(example_path))
    try:
        m = params.load("3rpr", {"actuation.mode": "effort"})
        return m, closed_loop(m, law, DURATION, RATE, gains={"kp": 1e4})
    finally:
        sys.path.remove(str(example_path))


@pytest.mark.parametrize("law", ["hold", "rpr_hold_controller.hold:Hold"])
def test_the_example_plugin_drives_a_lockstep_run_as_offline(ros, tmp_path, example_path,
                                                             law):
    # From the moving reference (initial_state trajectory) Hold does work at once (rho_1 is
    # pulled back while the other chains carry the platform on): its efforts through
    # controller_node equal the offline loop's bit for bit, gains given as parameters.
    m, offline = offline_hold(example_path, law)
    joints, log = lockstep(ros, tmp_path, law, **{"gains.kp": 1e4})
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    assert len(effort) == SAMPLES
    assert np.abs(offline.effort[1:, 0]).max() > 1.0  # N: the hold is working
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])
    assert f"controller {law} on rho_1, theta_1, phi_p" in log


@pytest.mark.parametrize("law", ["hold", "rpr_hold_controller.hold:Hold"])
def test_the_example_plugin_runs_in_the_simulators_own_loop_as_offline(ros, tmp_path,
                                                                      example_path, law):
    # the same plugin found by entry point name or module:Class by simulator_node itself
    m, offline = offline_hold(example_path, law)
    out = tmp_path / "probe.pkl"
    probe = ros("probe", str(out), f"{topics.JOINT_STATES.name}={SAMPLES}",
                f"{topics.PLATFORM_POSE.name}={SAMPLES}")
    sim = ros("simulator_node", manipulator="3rpr", controller=law, duration=DURATION,
              wait_for_subscribers=1, **{"gains.kp": 1e4})
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=20)
    joints = read_probe(out)[0][topics.JOINT_STATES.name]
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])
    assert f"from controller {law} (in process)" in sim.stderr


def test_the_example_plugin_holds_a_run_at_rest_to_its_end(ros, tmp_path):
    # initial_state rest: the robot starts still, Hold keeps rho_1 where it is and nothing
    # else pushes (no load): 0.5 s end with exit 0, every rho_1 the start value exactly
    joints, _ = lockstep(ros, tmp_path, "hold", ["actuation.initial_state=rest"], 0.5)
    rho = [j.position[0] for j in joints]
    assert len(rho) == 501 and set(rho) == {rho[0]}


@pytest.mark.parametrize("law, line", [
    ("hostile:Raises", "controller hostile:Raises: update at t = 0.003 s raised "
                       "ZeroDivisionError: the plugin divided by zero"),
    ("hostile:ReturnsNan", "controller hostile:ReturnsNan: update at t = 0.003 s returned "
                           "rho_1 = nan: efforts must be finite"),
    ("hostile:WrongLength", "update at t = 0.003 s returned 2 value(s) of shape (2,), "
                            "expected 3 efforts (rho_1, theta_1, phi_p)"),
    ("hostile:Exits", "update at t = 0.003 s raised SystemExit: 0"),
    ("broken_import:Plugin", "controller broken_import:Plugin: import failed (ImportError: "
                             "this module needs a driver that is not installed)"),
    ("hostile:NotAPlugin", "is not a subclass of rpr_flex_ros.control.plugin.Plugin"),
    ("hostile:BadConfigure", "controller hostile:BadConfigure: configure failed "
                             "(RuntimeError: no hardware here)"),
    ("hostile:BadGainType", "gain weights = (1.0, 2.0) cannot be a ROS parameter"),
])
def test_a_hostile_plugin_ends_controller_node_with_one_line(ros, law, line):
    ctrl = ros("controller_node", manipulator="3rpr", law=law)
    sim = ros("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
              duration=0.05, peer_timeout=5.0)
    assert_clean_exit(ctrl, code=2)
    errors = [e for e in ctrl.stderr.splitlines() if "[ERROR]" in e]
    assert len(errors) == 1 and line in errors[0], ctrl.stderr
    sim.signal()
    sim.wait()


def test_an_update_that_never_returns_is_ended_by_the_watchdog(ros):
    ctrl = ros("controller_node", manipulator="3rpr", law="hostile:Hangs", update_timeout=1.0)
    ros("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
        duration=0.05, peer_timeout=30.0)
    ctrl.wait_for_line("hostile: hanging")
    start = time.monotonic()
    assert_clean_exit(ctrl, code=2, timeout=30)
    assert time.monotonic() - start < 10.0  # 1 s of timeout, polled every 50 ms
    assert ("controller hostile:Hangs: update at t = 0.003 s has not returned after 1 s "
            "(update timeout)") in ctrl.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_during_a_long_update_exits_0(ros, sig):
    # the plugin sleeps 60 s in a callback; the README promises exit 0 on Ctrl-C / SIGTERM
    # (the C++ events executor shut down under a running callback aborted: exit 134)
    ctrl = ros("controller_node", manipulator="3rpr", law="hostile:Sleeps", update_timeout=0.0)
    sim = ros("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
              duration=0.05, peer_timeout=0.0)
    ctrl.wait_for_line("hostile: sleeping")
    ctrl.signal(sig)
    start = time.monotonic()
    assert_clean_exit(ctrl, code=0, timeout=30)
    assert time.monotonic() - start < 15.0
    sim.signal()
    sim.wait()


def test_a_plugin_slower_than_its_sample_is_said_once_with_how_much(ros):
    # at rest, zero efforts keep the robot still: the run lasts its 1.5 s
    rest = ["actuation.initial_state=rest"]
    ctrl = ros("controller_node", manipulator="3rpr", law="hostile:Slow", publish_rate=100.0,
               overrides=rest)
    sim = ros("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
              duration=1.5, publish_rate=100.0, overrides=rest)
    assert_clean_exit(sim, timeout=120)
    ctrl.signal()
    assert_clean_exit(ctrl)
    said = [e for e in ctrl.stderr.splitlines() if "cannot run in real time" in e]
    assert len(said) == 1, ctrl.stderr
    # each update sleeps 20 ms of its 10 ms sample: 2 times, more on a loaded machine
    ratio = float(said[0].split(" times the ")[0].rsplit(" ", 1)[1])
    assert 1.9 < ratio < 10.0, said[0]
    assert "its last 100 updates" in said[0] and "151 updates" in ctrl.stderr


# ---------------------------------------------------------------- hostile messages

def change_list(m, rows) -> str:
    return json.dumps({"trajectory": identity(m)[1], "changes": rows})


def change(start, blend=0.05, radius=0.03, frequency=10.0, centre=None) -> dict:
    return {"start_s": start, "blend_time_s": blend, "radius_m": radius,
            "frequency_hz": frequency, "orientation_rad": 0.0, "centre_m": centre}


DIGITS = "9" * 400
HOSTILE_LISTS = [  # (how the valid one-change list is edited, what the line says)
    (lambda text: "[" * 50_000, "nested 50000 deep, more than 8"),
    (lambda text: text.replace('"start_s": 1.0', f'"start_s": {DIGITS}'),
     "a number of 400 characters, more than 40"),
    (lambda text: text.replace('"centre_m": null', f'"centre_m": [{DIGITS}, 0.0]'),
     "a number of 400 characters, more than 40"),
    (lambda text: text.replace('"radius_m": 0.03', '"radius_m": -Infinity'),
     "radius_m = -inf is not a finite number"),
    (lambda text: '{"trajectory": {"a": [[[[[[[1]]]]]]]}, "changes": []}', "nested 9 deep"),
]


@pytest.mark.parametrize("edit, why", HOSTILE_LISTS)
def test_a_hostile_change_list_is_ignored_with_one_line(ros, tmp_path, edit, why):
    # RecursionError (50,000 nested [) or OverflowError (a 400-digit number) ended the node
    m = params.load("3rpr")
    ctrl = ros("controller_node", manipulator="3rpr")
    ctrl.wait_for_line("controller pd on")
    data = tmp_path / "changes.json"
    data.write_text(edit(change_list(m, [change(1.0)])))
    ros("foreign", "changes", str(data))
    ctrl.wait_for_line(re.escape(f"ignoring {topics.TRAJECTORY_CHANGES.name}: ") + ".*"
                       + re.escape(why), timeout=60)
    assert ctrl.popen.poll() is None, ctrl.stderr  # still running
    ctrl.signal()
    assert_clean_exit(ctrl)


def test_a_long_valid_change_list_costs_one_bounded_callback(ros, tmp_path):
    # 1000 changes, blends of 10 s at 100 Hz: ~300 s in one callback before (the lockstep
    # loop died of peer_timeout), and every later sample cost 156 ms. The changes start at
    # t = 100 s, so the run below tracks the unchanged reference: bit for bit offline.
    m = params.load("3rpr", {"actuation.mode": "effort"})
    rows = [change(100.0 + k, blend=10.0, frequency=100.0 if k % 2 else 10.0)
            for k in range(messages.MAX_CHANGES)]
    data = tmp_path / "changes.json"
    data.write_text(change_list(m, rows))
    assert len(data.read_text()) > 100_000
    ctrl = ros("controller_node", manipulator="3rpr")
    ros("foreign", "changes", str(data))
    start = time.monotonic()
    ctrl.wait_for_line("following 1000 trajectory changes from t = 100 s", timeout=60)
    assert time.monotonic() - start < 30.0
    out = tmp_path / "probe.pkl"
    probe = ros("probe", str(out), f"{topics.JOINT_STATES.name}={SAMPLES}",
                f"{topics.PLATFORM_POSE.name}={SAMPLES}")
    sim = ros("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
              duration=DURATION, wait_for_subscribers=1, peer_timeout=5.0)
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=20)
    joints = read_probe(out)[0][topics.JOINT_STATES.name]
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[1:], closed_loop(m, "pd", DURATION, RATE).effort[1:])
    ctrl.signal()
    assert_clean_exit(ctrl)


@pytest.mark.parametrize("names, positions, why", [
    ("rho_1,rho_2", "0.1,0.1", "names [rho_1, rho_2] are not this model's"),
    ("rho_1,rho_2,rho_3,theta_1,theta_2,theta_3,phi_p", "0.1,0.1",
     "2 positions and 2 velocities for 7 names"),
    ("rho_1,rho_2,rho_3,theta_1,theta_2,theta_3,phi_p", "0.1,0.1,0.1,2.4,-1.7,0.4,nan",
     "a position or velocity is not finite"),
])
def test_a_foreign_joint_state_is_ignored_with_one_line(ros, names, positions, why):
    # a foreign /rpr/joint_states with 2 positions raised IndexError in the law (exit 1)
    ctrl = ros("controller_node", manipulator="3rpr")
    ctrl.wait_for_line("controller pd on")
    peer = ros("foreign", "joints", names, positions, "20")
    peer.wait_for_line("foreign: sent 20")
    ctrl.wait_for_line(re.escape(f"ignoring {topics.JOINT_STATES.name}: {why}"), timeout=30)
    assert ctrl.popen.poll() is None, ctrl.stderr
    peer.signal()
    peer.wait_for_line("foreign: 0 answers")
    ctrl.signal()
    assert_clean_exit(ctrl)
    assert len([e for e in ctrl.stderr.splitlines() if "ignoring" in e]) == 1  # throttled


def test_law_tip_keeps_a_bounded_number_of_unmatched_joint_states(ros):
    # valid joint states that never meet their tip deflection (none is published): law tip
    # held every one (RSS 76 -> 121 MB and growing); now MAX_PENDING at most, said once
    ctrl = ros("controller_node", manipulator="3rpr", law="tip")
    ctrl.wait_for_line("controller tip on")
    names = ",".join(Layout(3, 0).joint_names)
    peer = ros("foreign", "joints", names, "0.1,0.1,0.1,2.4,-1.7,0.4,0.0", "3000")
    peer.wait_for_line("foreign: sent 3000", timeout=120)
    ctrl.wait_for_line(f"{topics.JOINT_STATES.name}: more than 100 samples without their "
                       "other state topics; dropping the oldest", timeout=30)
    assert len([e for e in ctrl.stderr.splitlines() if "dropping" in e]) == 1
    peer.signal()
    ctrl.signal()
    assert_clean_exit(ctrl)
