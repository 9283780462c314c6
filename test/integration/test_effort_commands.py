"""Bad effort commands, a missing controller, a controller that breaks the robot and
saturation, through real processes: simulator_node in effort mode and a test controller
(commander.py) that answers every state sample with a fixed, good or bad, command.

Lockstep makes every case deterministic: the good command answers samples 0 and 1, the bad
one sample 2; the simulator refuses it with one error line, publishes nothing more, and
after peer_timeout exits 2 with one line naming the topic, the awaited stamp and the
refusal. What was published is finite and carries the good command's efforts."""
from __future__ import annotations

import re

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.model import params
from rpr_flex_ros.model.layout import Layout

from .harness import assert_clean_exit, read_probe, stamp_ns

RATE = 1000.0
PRISMATIC = "3rpr_prismatic"        # actuated rho_1, rho_2, rho_3, limits 200 N
JOINTS = "rho_1,rho_2,rho_3"
GOOD = (10.0, -20.0, 30.0)          # N, well inside the 200 N limits
GOOD_CMD = f"{JOINTS}:" + ",".join(f"{u:g}" for u in GOOD)
BAD_AT = 2                          # first sample answered with the bad command
PEER_TIMEOUT = 1.0                  # s of wall time: the test's only wait
TOPIC = topics.EFFORT_COMMAND.name


def run(launch, tmp_path, commander: dict | None, code: int, **sim):
    """simulator_node (effort mode) with commander.py answering; -> (simulator, joint
    states, platform poses) once the simulator exited with code."""
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}=0",
                   f"{topics.PLATFORM_POSE.name}=0")
    ctrl = None
    if commander is not None:
        ctrl = launch("commander", *(f"{k}={v}" for k, v in commander.items()))
        ctrl.wait_for_line("commander: up")
    values = dict(manipulator=PRISMATIC, actuation="effort", sync="lockstep",
                  peer_timeout=PEER_TIMEOUT, wait_for_subscribers=1, duration=0.05)
    sim = launch("simulator_node", **{**values, **sim})
    assert_clean_exit(sim, code)
    for proc in (probe, ctrl) if ctrl else (probe,):
        proc.signal()
        assert_clean_exit(proc, timeout=20)
    got, _ = read_probe(out)
    return sim, got.get(topics.JOINT_STATES.name, []), got.get(topics.PLATFORM_POSE.name, [])


def error_lines(sim, level="ERROR") -> list[str]:
    return [line.split("]: ", 1)[1].strip() for line in sim.lines
            if f"[{level}]" in line and "]: " in line]


def assert_finite(joints, poses) -> None:
    assert len(joints) == len(poses)
    for msg in joints:
        assert np.all(np.isfinite(np.r_[msg.position, msg.velocity, msg.effort]))
    for p in poses:
        assert np.all(np.isfinite([p.pose.position.x, p.pose.position.y,
                                   p.pose.orientation.z, p.pose.orientation.w]))


def actuated_efforts(joints, manipulator=PRISMATIC) -> np.ndarray:
    m = params.load(manipulator)
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    return np.array([np.array(j.effort)[slots] for j in joints])


@pytest.mark.parametrize("bad, shift, refusal", [
    (f"{JOINTS}:nan,0,0", 0, "effort command: rho_1 = nan must be finite"),
    (f"{JOINTS}:0,-inf,0", 0, "effort command: rho_2 = -inf must be finite"),
    ("rho_1,rho_2,rho_9:0,0,0", 0,
     "effort command: unknown joint 'rho_9' (known: rho_1, rho_2, rho_3, theta_1, theta_2, "
     "theta_3, phi_p)"),
    ("rho_1,rho_1,rho_3:0,0,0", 0, "effort command: joint 'rho_1' is named twice"),
    (f"{JOINTS},theta_1:0,0,0,0", 0,
     "effort command: joint 'theta_1' is not actuated (actuated: rho_1, rho_2, rho_3)"),
    (GOOD_CMD, -1, "effort command stamped t = 0.001 s is in the past: awaiting t = 0.002 s"),
    (GOOD_CMD, +1,
     "effort command stamped t = 0.003 s is in the future: awaiting t = 0.002 s"),
], ids=["nan", "inf", "unknown", "duplicate", "not-actuated", "past", "future"])
def test_a_bad_command_is_refused_with_one_line_and_nothing_is_integrated(
        launch, tmp_path, bad, shift, refusal):
    sim, joints, poses = run(launch, tmp_path, dict(good=GOOD_CMD, bad=bad, shift=shift,
                                                    **{"from": BAD_AT}), 2)
    assert error_lines(sim) == [
        f"ignoring {TOPIC}: {refusal}",
        f"no valid {TOPIC} for t = 0.002 s within peer_timeout = 1 s (last refused: "
        f"{refusal})"], sim.stderr
    # samples 0..2 only: the bad command answering t = 0.002 s was never integrated
    assert [stamp_ns(j) for j in joints] == [0, 1_000_000, 2_000_000]
    assert_finite(joints, poses)
    np.testing.assert_array_equal(actuated_efforts(joints), [(0, 0, 0), GOOD, GOOD])


def test_lockstep_without_a_controller_hints_then_exits_2_naming_the_topic(launch, tmp_path):
    # 6 s: > one NOTICE period (5 s), so the hint is seen repeated: at once and after 5 s
    sim, joints, _ = run(launch, tmp_path, None, 2, peer_timeout=6.0)
    hint = (f"lockstep: waiting for a controller (a publisher of {TOPIC} reading "
            f"{topics.JOINT_STATES.name})")
    assert error_lines(sim, "INFO").count(hint) == 2, sim.stderr
    assert error_lines(sim) == [f"lockstep: no controller within peer_timeout = 6 s: "
                                f"nothing publishes {TOPIC}"], sim.stderr
    assert joints == []  # nothing published before t = 0 was answered for


def test_a_controller_that_drives_a_link_out_of_its_stroke_stops_the_run(launch, tmp_path):
    sim, joints, poses = run(launch, tmp_path, dict(bad=f"{JOINTS}:200,-200,-200"), 2,
                             duration=1.0)
    [line] = error_lines(sim)
    assert "chain 1 left its stroke, rho_1 = " in line and "beyond the limit l = 0.2 m" in line
    t_fail = float(line.split("after t = ")[1].split(" s")[0])
    # every sample up to the interval that failed was published, finite; none after it
    assert stamp_ns(joints[-1]) == round(t_fail * 1e9)
    assert len(joints) == round(t_fail * RATE) + 1
    assert_finite(joints, poses)


def test_free_mode_applies_and_reports_the_saturated_efforts(launch, tmp_path):
    m = params.load(PRISMATIC)
    limits = np.array(m.actuation.limits)  # 200 N each (the file's)
    # 200 N leave the stroke after 12 ms (offline): 10 ms of sim, slowed to 0.2 s of wall
    sim, joints, poses = run(launch, tmp_path, dict(bad=f"{JOINTS}:1000,-1000,250"), 0,
                             sync="free", real_time_factor=0.05, duration=0.01)
    effort = actuated_efforts(joints)[1:]
    commanded = np.all(effort != 0, axis=1)
    assert commanded.any(), sim.stderr  # the commander answered during the run
    # every applied effort: zero (no command yet) or exactly the file's limit
    np.testing.assert_array_equal(effort[commanded], np.tile(limits * [1, -1, 1],
                                                             (commanded.sum(), 1)))
    assert np.all(effort[~commanded] == 0)
    assert_finite(joints, poses)


def test_free_mode_effort_timeout_drops_to_zero_once_per_silence(launch, tmp_path):
    """The commander answers samples 0..199 and then falls silent: after effort_timeout
    the efforts drop to zero with one warning. One warning per zero run in the applied
    efforts (the first: before any command came), whatever the machine's timing; the
    silence lasts 0.2 s of sim, >= 0.2 s of wall at real_time_factor 1, > effort_timeout.
    A slow reference (0.2 Hz) and small efforts keep the platform in its strokes for 0.4 s
    (at 10 Hz, zero efforts let it coast out of them after 57 ms: offline)."""
    small = (0.05, -0.1, 0.15)  # N
    sim, joints, poses = run(launch, tmp_path,
                             dict(good=f"{JOINTS}:" + ",".join(map(str, small)), until=200),
                             0, sync="free", real_time_factor=1.0, duration=0.4,
                             effort_timeout=0.05, overrides=["trajectory.frequency=0.2"])
    effort = actuated_efforts(joints)[1:]  # applied on [t_k-1, t_k]
    zero = np.all(effort == 0, axis=1)
    assert np.all(effort[~zero] == small)  # only the command, held, or zeros
    assert zero[-1] and not zero.all()     # commanded at some point, zero at the end
    zero_runs = int(zero[0]) + int(np.sum(zero[1:] & ~zero[:-1]))
    warnings = [w for w in error_lines(sim, "WARN") if "effort_timeout" in w]
    assert len(warnings) == zero_runs, sim.stderr
    assert warnings[-1].startswith(f"no {TOPIC} within effort_timeout = 0.05 s at t = ")
    assert warnings[-1].endswith(": efforts zero")
    assert_finite(joints, poses)


def test_lockstep_with_two_controllers_exits_2_naming_both(launch, tmp_path):
    # each would answer every sample, and which answer the loop integrated would be chance
    for name in ("ctrl_a", "ctrl_b"):
        launch("controller_node", "--ros-args", "-r", f"__node:={name}", manipulator="3rpr")
    sim = launch("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
                 duration=0.5)
    assert_clean_exit(sim, code=2)
    *refusals, last = error_lines(sim)
    assert last == (f"lockstep: 2 nodes publish {TOPIC} (/ctrl_a, /ctrl_b): one controller "
                    "per loop (a loop of its own: -r __ns:=/NAME)"), sim.stderr
    # until the second controller is discovered its answers come a sample late or twice:
    # each is refused with its line (which of the two is a matter of discovery timing)
    assert all(re.match(r"(ignoring /rpr/effort_command: )?(a second effort command stamped"
                        r"|effort command stamped t = [0-9.]+ s is in the past)", line)
               for line in refusals), sim.stderr
