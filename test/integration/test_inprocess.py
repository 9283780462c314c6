"""simulator_node running a controller plugin in its own loop (parameter controller), real
processes: the in-process loop, the lockstep loop over topics with controller_node and the
offline closed loop are one computation (the same plugin behind the same runner, the same
state at the same t_k, the same zero-order hold), so every published number is equal bit for
bit, paced or not."""
from __future__ import annotations

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.model.frames import base_frame
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.nodes import messages

from .harness import START_TIMEOUT, assert_clean_exit, read_probe, results, stamp_ns

RATE, DURATION = 1000.0, 2.0  # undamped links under a 1 kHz ZOH keep their stroke to ~3.5 s
SAMPLES = round(DURATION * RATE) + 1
STATE = (topics.JOINT_STATES, topics.MODAL_STATES, topics.PLATFORM_POSE)
RUN_TIMEOUT = START_TIMEOUT + 120 * DURATION  # s: lockstep at RTF ~0.05 on a loaded machine


def start_loop(launch, out, manipulator, law, rtf, ns, in_process):
    """One closed loop in namespace ns, recorded by a probe: the simulator running law
    itself, or in lockstep with controller_node beside it. Returns its processes."""
    remap = ("--ros-args", "-r", f"__ns:={ns}")
    probe = launch("probe", str(out), *[f"{t.name}={SAMPLES}" for t in STATE],
                   f"{topics.EFFORT_COMMAND.name}={SAMPLES - 1}", *remap)
    loop = {"controller": law} if in_process else {"actuation": "effort", "sync": "lockstep"}
    procs = [launch("controller_node", *remap, manipulator=manipulator, law=law)] \
        if not in_process else []
    sim = launch("simulator_node", *remap, manipulator=manipulator, duration=DURATION,
                 real_time_factor=rtf, wait_for_subscribers=1, **loop)
    return sim, probe, procs


def finish(sim, probe, procs) -> None:
    assert_clean_exit(sim, timeout=RUN_TIMEOUT)
    assert_clean_exit(probe, timeout=30)
    for proc in procs:
        proc.signal()
        assert_clean_exit(proc)


def arrays(got, m) -> dict[str, np.ndarray]:
    """The probe's messages as arrays: joint positions, rates, applied efforts (actuated
    slots), modal coordinates and rates, platform x, y, and the commands."""
    joints, modal = got[topics.JOINT_STATES.name], got[topics.MODAL_STATES.name]
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    poses = got[topics.PLATFORM_POSE.name]
    return {"q": np.array([j.position for j in joints]),
            "qd": np.array([j.velocity for j in joints]),
            "u": np.array([np.array(j.effort)[slots] for j in joints]),
            "eta": np.array([j.position for j in modal]),
            "eta_d": np.array([j.velocity for j in modal]),
            "xy": np.array([[p.pose.position.x, p.pose.position.y] for p in poses]),
            "command": np.array([c.effort for c in commands(got)])}


def commands(got) -> list:
    """The commands of samples 0..K-1, the ones applied (controller_node may also answer the
    last sample, which no interval follows)."""
    return got[topics.EFFORT_COMMAND.name][:SAMPLES - 1]


@pytest.mark.parametrize("manipulator", ["1rpr", "2rpr", "3rpr", "3rpr_prismatic"])
@pytest.mark.parametrize("law", ["pd", "tip"])
def test_in_process_equals_lockstep_equals_offline(launch, tmp_path, manipulator, law):
    m = params.load(manipulator, {"actuation.mode": "effort"})
    offline = closed_loop(m, law, DURATION, RATE)
    lay = Layout(m.n, m.r)
    joints = list(lay.joints)
    expected = {"q": offline.x[:, joints], "qd": offline.xd[:, joints],
                "u": offline.effort[1:], "eta": offline.x[:, lay.flexible],
                "eta_d": offline.xd[:, lay.flexible], "xy": offline.pose[:, :2]}
    limits = np.inf if m.actuation.limits is None else np.array(m.actuation.limits)
    for rtf in (0.0, 1.0):  # both loops at once, each in a namespace of its own
        runs = {}
        for in_process in (True, False):
            out = tmp_path / f"probe_{rtf:g}_{in_process}.pkl"
            ns = f"/{'inproc' if in_process else 'lockstep'}_{rtf:g}".replace(".", "_")
            runs[in_process] = (out, ns, start_loop(launch, out, manipulator, law, rtf, ns,
                                                    in_process))
        got = {}
        for in_process, (out, ns, procs) in runs.items():
            finish(*procs)
            got[in_process] = read_probe(out)[0]
            # every header names its namespace's base frame; beyond it the runs are equal
            base = base_frame(ns)
            for msg in [m for t in STATE for m in got[in_process][t.name]] + commands(
                    got[in_process]):
                assert msg.header.frame_id == base, (msg.header.frame_id, base)
                msg.header.frame_id = ""
        for in_process, msgs in got.items():
            where = f"{'in-process' if in_process else 'lockstep'} at RTF {rtf:g}"
            stamps = [stamp_ns(p) for p in msgs[topics.PLATFORM_POSE.name]]
            assert stamps == [messages.sample_ns(k, RATE) for k in range(SAMPLES)], where
            a = arrays(msgs, m)
            for key, want in expected.items():
                got_key = a[key][1:] if key == "u" else a[key]
                np.testing.assert_array_equal(got_key, want, err_msg=f"{key}, {where}")
            # the command stamped t_k is the plugin's; the joint efforts its saturated value
            assert [stamp_ns(c) for c in commands(msgs)] == stamps[:-1], where
            np.testing.assert_array_equal(np.clip(a["command"], -limits, limits),
                                          offline.effort[1:], err_msg=f"command, {where}")
        for topic in STATE:  # field for field, stamps included
            assert got[True][topic.name] == got[False][topic.name], f"{topic.name} at {rtf:g}"
        assert commands(got[True]) == commands(got[False]), f"commands at {rtf:g}"


def test_a_live_gain_is_checked_and_used_from_the_next_sample(launch, tmp_path):
    """Paused at t = 0, `ros2 param set` of gains.kp_rho: nan and -1 are refused with the
    reason (rclpy's range check of the descriptor), 3e4 is taken; played, the run is the offline loop with that gain, bit for bit
    (a refused value applied, or the change lost, would change every effort)."""
    name, law, duration = "2rpr", "tip", 0.1
    samples = round(duration * RATE) + 1
    m = params.load(name, {"actuation.mode": "effort"})
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}={samples}",
                   f"{topics.PLATFORM_POSE.name}={samples}")
    sim = launch("simulator_node", manipulator=name, controller=law, duration=duration,
                 start_paused=True, wait_for_subscribers=1, real_time_factor=0.0)
    set_gain = [f"param:/simulator_node:gains.kp_rho:{v}" for v in ("nan", "-1.0", "3e4")]
    client = launch("control", *set_gain, "play")
    assert_clean_exit(client)
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=30)
    nan, negative, taken = results(client)["param"]
    for refused in (nan, negative):  # the descriptor's range (see also the unbounded gain's)
        assert not refused["successful"] and "out of range" in refused["reason"], refused
    assert taken["successful"], taken
    joints = read_probe(out)[0][topics.JOINT_STATES.name]
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    tuned = closed_loop(m, law, duration, RATE, gains={"kp_rho": 3e4})
    np.testing.assert_array_equal(effort[1:], tuned.effort[1:])
    assert np.any(tuned.effort[1:] != closed_loop(m, law, duration, RATE).effort[1:])
