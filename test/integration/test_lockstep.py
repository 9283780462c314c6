"""Lockstep closed loop through real processes: simulator_node (effort, lockstep) and
controller_node give, sample for sample, the offline closed loop's numbers."""
from __future__ import annotations

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.control.laws import Controller
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params

from .harness import assert_clean_exit, read_probe, stamp_ns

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


@pytest.mark.parametrize("manipulator, law", [("3rpr", "tip")])
def test_lockstep_is_the_offline_closed_loop_bit_for_bit(launch, tmp_path, manipulator, law):
    m = params.load(manipulator, {"actuation.mode": "effort"})
    offline = closed_loop(m, Controller(m, law), DURATION, RATE)
    got = lockstep_run(launch, tmp_path, manipulator, law, 0.0)
    poses = got[topics.PLATFORM_POSE.name]
    joints = got[topics.JOINT_STATES.name]
    assert [stamp_ns(p) for p in poses] == [round(k * 1e9 / RATE) for k in range(SAMPLES)]
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
    np.testing.assert_array_equal(xy, offline.pose[:, :2])
    slots = [topics.joint_names(m.n).index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])
    # and a second run at real time gives the same payloads, field for field (not the
    # serialised bytes: CDR padding is not initialised, it differs from run to run)
    again = lockstep_run(launch, tmp_path, manipulator, law, 1.0)
    assert again[topics.PLATFORM_POSE.name] == poses
    assert again[topics.JOINT_STATES.name] == joints
