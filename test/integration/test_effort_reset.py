"""A reset in effort mode (std_srvs ~/reset, the same Control.reset as Simulation
Interfaces' reset_simulation) clears the held efforts and the lockstep wait: the run after
it starts at t = 0 with zero efforts, waits for the command stamped 0 and equals a fresh
run payload for payload; a reset also ends a lockstep wait for a command that never comes."""
from __future__ import annotations

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.model.layout import Layout

from .harness import assert_clean_exit, read_probe, results, runs, stamp_ns

RATE, DURATION, STEPS = 1000.0, 0.03, 10
SAMPLES = round(DURATION * RATE) + 1
RECORDED = (topics.JOINT_STATES, topics.TIP_DEFLECTION, topics.PLATFORM_POSE)


def recorded(launch, out, counts: dict):
    return launch("probe", str(out), *(f"{t.name}={counts.get(t, 0)}" for t in RECORDED))


def test_reset_in_lockstep_restarts_a_run_equal_to_a_fresh_one(launch, tmp_path):
    """Paused, 10 steps, reset, play to the end with controller_node: the run after the
    reset is the offline closed loop (a fresh lockstep run is, test_lockstep) and its first
    samples are those of the run before, field for field (not the serialised bytes: CDR
    padding is not initialised)."""
    out = tmp_path / "probe.pkl"
    probe = recorded(launch, out, {})
    ctrl = launch("controller_node", manipulator="3rpr", law="pd")
    sim = launch("simulator_node", manipulator="3rpr", actuation="effort", sync="lockstep",
                 duration=DURATION, start_paused="true", step_count=str(STEPS),
                 real_time_factor=0.0, wait_for_subscribers=1)
    sim.wait_for_line("simulation paused")
    client = launch("control", "step", "reset", "play")
    assert_clean_exit(sim)
    assert_clean_exit(client)
    assert [r["success"] for op in ("step", "reset", "play")
            for r in results(client)[op]] == [True] * 3
    for proc in (probe, ctrl):
        proc.signal()
        assert_clean_exit(proc, timeout=20)
    got, _ = read_probe(out)
    split = {t: runs(got[t.name]) for t in RECORDED}
    for topic, (before, after) in split.items():
        assert len(before) == STEPS + 1 and len(after) == SAMPLES, topic.name
        assert after[:STEPS + 1] == before, topic.name  # every field equal
    m = params.load("3rpr", {"actuation.mode": "effort"})
    offline = closed_loop(m, "pd", DURATION, RATE)
    poses = split[topics.PLATFORM_POSE][1]
    assert [stamp_ns(p) for p in poses] == [round(k * 1e9 / RATE) for k in range(SAMPLES)]
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
    np.testing.assert_array_equal(xy, offline.pose[:, :2])
    joints = split[topics.JOINT_STATES][1]
    slots = [Layout(m.n, m.r).joint_names.index(j) for j in m.actuated]
    effort = np.array([np.array(j.effort)[slots] for j in joints])
    np.testing.assert_array_equal(effort[0], 0.0)  # nothing held over the reset
    np.testing.assert_array_equal(effort[1:], offline.effort[1:])


RESETS = {  # the reset of each service set: (fixture, control op, its answer)
    "std_srvs": ("launch", "reset", {"success": True, "message": "done"}),
    "simulation_interfaces": ("launch_jazzy", "sireset", {"result": 1, "message": ""}),
}


@pytest.mark.parametrize("services", RESETS)
def test_a_reset_ends_a_lockstep_wait_for_a_command_that_does_not_come(request, tmp_path,
                                                                       services):
    """The commander answers samples 0..4 only: the simulator waits at t = 5 ms (peer_timeout
    0: for ever, the hint every 5 s). A reset there (std_srvs ~/reset or Simulation
    Interfaces' reset_simulation, RESULT_OK = 1) is done at once and the new run is the old
    one again, payload for payload, up to the same wait."""
    fixture, op, answer = RESETS[services]
    launch = request.getfixturevalue(fixture)
    last = 5
    out = tmp_path / "probe.pkl"
    probe = recorded(launch, out, {t: 2 * (last + 1) for t in RECORDED})
    ctrl = launch("commander", "good=rho_1,rho_2,rho_3:0.5,-1,1.5", f"until={last}")
    ctrl.wait_for_line("commander: up")
    sim = launch("simulator_node", manipulator="3rpr_prismatic", actuation="effort",
                 sync="lockstep", peer_timeout=0.0, wait_for_subscribers=1)
    sim.wait_for_line(rf"waiting for {topics.EFFORT_COMMAND.name} stamped t = 0.005 s")
    client = launch("control", op)
    assert_clean_exit(client)
    assert results(client)[op] == [answer]
    assert_clean_exit(probe)  # it has both runs' samples 0..5
    for proc in (sim, ctrl):
        proc.signal()
        assert_clean_exit(proc, timeout=20)
    got, _ = read_probe(out)
    for topic in RECORDED:
        before, after = runs(got[topic.name])
        assert [stamp_ns(m) for m in after] == [k * 1_000_000 for k in range(last + 1)]
        assert after == before, topic.name  # every field equal
