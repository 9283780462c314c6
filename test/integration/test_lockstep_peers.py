"""A lockstep controller that misbehaves or dies, through real processes (issues 17 and 18):
the loop never stalls for ever and never changes without a word.

- One node answering a sample twice (u, then 1.5 u, same stamp): the first answer is kept
  and the second refused with a line, so the run is the one-answer run bit for bit.
- A controller that leaves the graph ends the run at once with one line naming it, exit 2:
  a clean exit at once, a SIGKILL or a SIGSTOP past the DDS lease once its lease ends,
  with peer_timeout 0 (wait for ever) too; a stop within the lease resumes the very run.
"""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.model.layout import Layout

from .harness import assert_clean_exit, read_probe, stamp_ns
from .test_effort_commands import GOOD_CMD, PRISMATIC, error_lines

EXIT_ERROR = 2
RATE = 1000.0
LEASE = 10.0        # s: leaseDuration of the shipped Fast DDS profile (fast_announce.xml)
LEFT = "lockstep: the controller /controller_node left the graph"


def lockstep(launch, tmp_path, duration: float, peer_timeout: float, rtf: float = 0.0):
    """probe and simulator_node (3-RPR prismatic, lockstep, waiting for the probe)."""
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}=0",
                   f"{topics.PLATFORM_POSE.name}=0")
    sim = launch("simulator_node", manipulator=PRISMATIC, actuation="effort",
                 sync="lockstep", duration=duration, real_time_factor=rtf,
                 peer_timeout=peer_timeout, wait_for_subscribers=1)
    return out, probe, sim


def joints_of(out, probe) -> list:
    probe.signal()
    assert_clean_exit(probe, timeout=30)
    got, _ = read_probe(out)
    return got[topics.JOINT_STATES.name]


def test_a_second_answer_to_a_sample_is_refused_and_the_first_kept(launch, tmp_path):
    runs = {}
    for twice in (None, 1.5):
        folder = tmp_path / f"twice_{twice}"
        folder.mkdir()
        ctrl = launch("commander", f"good={GOOD_CMD}",
                      *([f"twice={twice}"] if twice else []))
        ctrl.wait_for_line("commander: up")
        # 30 ms: the fixed command drives chain 3 out of its stroke at 33 ms
        out, probe, sim = lockstep(launch, folder, 0.03, peer_timeout=10.0)
        assert_clean_exit(sim)
        runs[twice] = joints_of(out, probe), sim
        ctrl.signal()
        assert_clean_exit(ctrl)
    (once, _), (twice, sim) = runs[None], runs[1.5]
    assert len(once) == len(twice) == 31
    assert once == twice  # every sample integrated the first answer
    refused = [line for line in error_lines(sim) if "a second effort command stamped" in line]
    assert refused and all("the first one is kept" in line for line in refused), sim.stderr
    assert len(refused) <= 3  # one line per NOTICE s, not one per sample


@pytest.mark.parametrize("how, peer_timeout, within", [
    ("exit", 0.0, 5.0),            # SIGTERM: controller_node exits 0, its node leaves at once
    ("exit", 60.0, 5.0),           # ... long before a peer timeout
    ("kill", 0.0, LEASE + 8.0),    # SIGKILL: the graph forgets it when its lease ends
])
def test_a_controller_that_leaves_ends_the_run_naming_it(launch, tmp_path, how,
                                                          peer_timeout, within):
    ctrl = launch("controller_node", manipulator=PRISMATIC, law="pd")
    out, probe, sim = lockstep(launch, tmp_path, 0.0, peer_timeout, rtf=0.2)
    probe.wait_for_line(f"probe: 100 messages on {topics.JOINT_STATES.name}")
    if how == "exit":
        ctrl.signal(signal.SIGTERM)
        assert_clean_exit(ctrl)
    else:
        os.kill(ctrl.popen.pid, signal.SIGKILL)
    gone = time.monotonic()
    assert_clean_exit(sim, EXIT_ERROR, timeout=within + 30.0)
    assert time.monotonic() - gone < within, sim.stderr
    (line,) = error_lines(sim)
    assert line.startswith(LEFT), line
    joints = joints_of(out, probe)
    assert [stamp_ns(j) for j in joints] == [round(k * 1e9 / RATE) for k in range(len(joints))]


def stopped_run(launch, tmp_path, stop_for: float):
    """A lockstep run (peer_timeout 0) whose controller is stopped (SIGSTOP) for stop_for
    s at about t = 0.1 s and continued."""
    ctrl = launch("controller_node", manipulator=PRISMATIC, law="pd")
    out, probe, sim = lockstep(launch, tmp_path, 0.3, peer_timeout=0.0, rtf=0.5)
    probe.wait_for_line(f"probe: 100 messages on {topics.JOINT_STATES.name}")
    os.kill(ctrl.popen.pid, signal.SIGSTOP)
    time.sleep(stop_for)
    os.kill(ctrl.popen.pid, signal.SIGCONT)
    return ctrl, out, probe, sim


def test_a_controller_stopped_past_its_lease_ends_the_run(launch, tmp_path):
    ctrl, out, probe, sim = stopped_run(launch, tmp_path, LEASE + 3.0)
    assert_clean_exit(sim, EXIT_ERROR, timeout=30)
    (line,) = error_lines(sim)
    assert line.startswith(LEFT), line
    ctrl.signal()
    joints_of(out, probe)


def test_a_controller_stopped_within_its_lease_resumes_the_same_run(launch, tmp_path):
    ctrl, out, probe, sim = stopped_run(launch, tmp_path, 6.0)
    assert_clean_exit(sim, timeout=60)
    ctrl.signal()
    assert_clean_exit(ctrl)
    joints = joints_of(out, probe)
    m = params.load(PRISMATIC, {"actuation.mode": "effort"})
    offline = closed_loop(m, "pd", 0.3, RATE)
    assert len(joints) == 301
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])
