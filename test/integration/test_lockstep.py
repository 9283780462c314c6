"""Lockstep closed loop through real processes: simulator_node (effort, lockstep) and
controller_node give, sample for sample, the offline closed loop's numbers."""
from __future__ import annotations

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.model.trajectory import Plan

from .harness import assert_clean_exit, read_probe, results, stamp_ns

RATE, DURATION = 1000.0, 0.05
SAMPLES = round(DURATION * RATE) + 1


def lockstep_run(launch, tmp_path, manipulator, law, rtf):
    out = tmp_path / f"probe_{rtf}.pkl"
    probe = launch("probe", str(out), f"{topics.PLATFORM_POSE.name}={SAMPLES}",
                   f"{topics.JOINT_STATES.name}={SAMPLES}")
    ctrl = launch("controller_node", manipulator=manipulator, law=law)
    sim = launch("simulator_node", manipulator=manipulator, actuation="effort",
                 sync="lockstep", duration=DURATION, real_time_factor=rtf,
                 wait_for_subscribers=1)
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=20)
    ctrl.signal()
    assert_clean_exit(ctrl)
    got, _ = read_probe(out)
    return got


@pytest.mark.parametrize("manipulator, law", [("3rpr", "tip"), ("3rpr_prismatic", "pd")])
def test_lockstep_is_the_offline_closed_loop_bit_for_bit(launch, tmp_path, manipulator, law):
    m = params.load(manipulator, {"actuation.mode": "effort"})
    offline = closed_loop(m, law, DURATION, RATE)
    got = lockstep_run(launch, tmp_path, manipulator, law, 0.0)
    poses = got[topics.PLATFORM_POSE.name]
    joints = got[topics.JOINT_STATES.name]
    assert [stamp_ns(p) for p in poses] == [round(k * 1e9 / RATE) for k in range(SAMPLES)]
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
    np.testing.assert_array_equal(xy, offline.pose[:, :2])
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])
    # and a second run at real time gives the same payloads, field for field (not the
    # serialised bytes: CDR padding is not initialised, it differs from run to run)
    again = lockstep_run(launch, tmp_path, manipulator, law, 1.0)
    assert again[topics.PLATFORM_POSE.name] == poses
    assert again[topics.JOINT_STATES.name] == joints


def test_two_loops_on_one_domain_keep_to_their_namespaces(launch, tmp_path):
    """Two lockstep loops on one DDS domain (two closedloop runs, or users sharing a graph),
    each in a namespace of its own, the same manipulator under laws pd and tip: each is its
    own offline closed loop bit for bit. A command or a state crossing over would change the
    efforts (the laws differ from the first sample with a deflection on)."""
    name, runs = "2rpr", {"/loop_a": "pd", "/loop_b": "tip"}
    m = params.load(name, {"actuation.mode": "effort"})
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    procs = {}
    for ns, law in runs.items():
        remap = ("--ros-args", "-r", f"__ns:={ns}")
        out = tmp_path / f"probe{ns.replace('/', '_')}.pkl"
        probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}={SAMPLES}",
                       f"{topics.PLATFORM_POSE.name}={SAMPLES}", *remap)
        ctrl = launch("controller_node", *remap, manipulator=name, law=law)
        sim = launch("simulator_node", *remap, manipulator=name, actuation="effort",
                     sync="lockstep", duration=DURATION, real_time_factor=0.0,
                     wait_for_subscribers=1)
        procs[ns] = (out, probe, ctrl, sim)
    for ns, law in runs.items():
        out, probe, ctrl, sim = procs[ns]
        assert_clean_exit(sim)
        assert_clean_exit(probe, timeout=20)
        ctrl.signal()
        assert_clean_exit(ctrl)
        joints = read_probe(out)[0][topics.JOINT_STATES.name]
        offline = closed_loop(m, law, DURATION, RATE)
        effort = np.array([np.array(j.effort)[slots] for j in joints])
        assert len(effort) == SAMPLES
        np.testing.assert_array_equal(effort[1:], offline.effort[1:], err_msg=f"{ns} ({law})")


@pytest.mark.parametrize("loop", ["lockstep", "in-process"])
def test_a_live_trajectory_change_reaches_the_controller(launch, tmp_path, loop):
    """`ros2 param set /trajectory_node radius 0.02` before the run: the change blends from
    the end of the t = 0 preview. A controller started after it (the change list is latched)
    tracks the same plan, in controller_node or in the simulator's own loop, so the loop is
    the offline closed loop along the changed plan bit for bit, and not the unchanged one
    (which differs from the blend's start)."""
    name, law, duration = "3rpr", "pd", 0.12
    samples = round(duration * RATE) + 1
    traj = launch("trajectory_node", manipulator=name)
    client = launch("control", "param:/trajectory_node:radius:0.02")
    client.wait_for_line("control: done")
    assert results(client)["param"] == [{"successful": True, "reason": ""}]
    blend = traj.wait_for_line(r"blend from t = (\S+) s over (\S+) s")
    start, blend_time = float(blend.group(1)), float(blend.group(2))
    following = f"following the trajectory change from t = {start:g} s over {blend_time:g} s"
    ctrl, drive = None, {"controller": law}
    if loop == "lockstep":
        ctrl, drive = launch("controller_node", manipulator=name, law=law), \
            {"actuation": "effort", "sync": "lockstep"}
        ctrl.wait_for_line(following)
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}={samples}",
                   f"{topics.PLATFORM_POSE.name}={samples}")
    sim = launch("simulator_node", manipulator=name, duration=duration, real_time_factor=0.0,
                 wait_for_subscribers=1, **drive)
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=20)
    for proc in (ctrl, traj) if ctrl else (traj,):
        proc.signal()
        assert_clean_exit(proc)
    follower = ctrl or sim
    assert following in follower.stderr and "[ERROR]" not in follower.stderr, follower.stderr

    m = params.load(name, {"actuation.mode": "effort"})
    plan = Plan(m).changed(start, blend_time, radius=0.02)
    changed = closed_loop(m, law, duration, RATE, plan=plan)
    unchanged = closed_loop(m, law, duration, RATE)
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    joints = read_probe(out)[0][topics.JOINT_STATES.name]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[1:], changed.effort[1:])
    # the effort at t_k is computed at t_k-1: along the blend from the sample after its start
    after = round(start * RATE) + 2
    assert np.all(np.any(changed.effort[after:] != unchanged.effort[after:], axis=1))


@pytest.mark.parametrize("loop", ["in-process", "lockstep"])
def test_the_launcher_closes_the_loop(launch, tmp_path, loop):
    """`launcher --law tip`: trajectory and simulator running the law in its own loop (or,
    --loop lockstep, simulator in lockstep with controller_node) in one namespace, the
    offline closed loop bit for bit; a law that is none ends it with exit 2."""
    name, law, ns = "2rpr", "tip", "/loop_l"
    m = params.load(name, {"actuation.mode": "effort"})
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}={SAMPLES}",
                   f"{topics.PLATFORM_POSE.name}={SAMPLES}", "--ros-args", "-r", f"__ns:={ns}")
    pipe = launch("launcher", "-m", name, "--namespace", ns, "--law", law, "--loop", loop,
                  duration=DURATION, real_time_factor=0.0, wait_for_subscribers=1)
    assert_clean_exit(pipe)
    assert_clean_exit(probe, timeout=20)
    assert "[ERROR]" not in pipe.stderr and "unknown parameter" not in pipe.stderr, pipe.stderr
    offline = closed_loop(m, law, DURATION, RATE)
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    joints = read_probe(out)[0][topics.JOINT_STATES.name]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])

    bad = launch("launcher", "-m", name, "--namespace", "/loop_bad", "--law", "lqr",
                 "--loop", loop, duration=DURATION)
    assert_clean_exit(bad, code=2)
    assert "controller 'lqr' is not installed (installed: pd, tip" in bad.stderr
    node = "simulator_node" if loop == "in-process" else "controller_node"
    assert f"[ERROR] [launcher]: {node} exited 2" in bad.stderr
