"""ROS 2 Simulation Interfaces on the simulator, in a Jazzy venv (simulation_interfaces is
built by ../shared/jazzy/install.sh; these tests skip with one line where it is absent).

One paused 1-RPR run driven through every service and the action, the probe recording
what the simulator published: steps are samples equal to the unpaused run's, a cancelled
action stops between two steps, STOPPED is a reset to t = 0.
"""
from __future__ import annotations

import re
import signal

import numpy as np

from rpr_flex_ros import topics
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.model.layout import Layout

from .harness import assert_clean_exit, positions, read_probe, results, runs, stamp_ns
from .test_sim_control import QUIET, RATE

# simulation_interfaces 1.5.1 numbers (msg/Result.msg, msg/SimulationState.msg, ...)
OK, UNSUPPORTED, FAILED = 1, 0, 4
ALREADY = 101
STOPPED, PLAYING, PAUSED = 0, 1, 2
SUCCEEDED, CANCELED = 4, 5  # action_msgs/GoalStatus
FEATURES = {20, 24, 25, 26, 31, 32, 33}  # reset; state get/set/pause; step single/multi/action
BIG = 1_000_000  # steps of the goal that is cancelled


def test_simulation_interfaces_pause_step_action_cancel_stop(launch_jazzy, tmp_path):
    out = tmp_path / "probe.pkl"
    probe = launch_jazzy("probe", str(out), f"{topics.JOINT_STATES.name}=0",
                         f"{topics.PLATFORM_POSE.name}=0")
    sim = launch_jazzy("simulator_node", manipulator="1rpr", reference_source="internal",
                       real_time_factor=0.0, start_paused="true", wait_for_subscribers=1)
    client = launch_jazzy("control", "features", "state", "set:paused", "sistep:10",
                          f"quiet:{QUIET}:{10 * 1_000_000}", "action:20", "action:1000000:5",
                          "set:stopped", "state", "set:playing", "sistep:1", "sireset:1",
                          "set:quitting")
    client.wait_for_line("control: done")
    assert_clean_exit(sim)  # QUITTING ends the node, exit 0
    assert "services: simulation_interfaces" in sim.stderr
    probe.signal(signal.SIGTERM)
    assert_clean_exit(probe, timeout=20)
    got = results(client)

    features = got["features"][0]["features"]
    assert set(features) == FEATURES and len(features) == len(FEATURES)
    assert [r["state"] for r in got["state"]] == [PAUSED, STOPPED]
    assert [r["result"] for r in got["set"]] == [ALREADY, OK, OK, OK]
    assert got["quiet"][0]["clock_messages"] == 0
    step10, step_playing = got["sistep"]
    assert step10["result"] == OK
    assert step_playing["result"] == FAILED and "paused" in step_playing["message"]
    assert got["sireset"][0]["result"] == UNSUPPORTED  # time without state: not offered

    done, cancelled = got["action"]
    assert done["status"] == SUCCEEDED and done["result"] == OK
    fb = done["feedback"]
    assert fb[-1] == [20, 0] and all(c + r == 20 for c, r in fb)
    assert [c for c, _ in fb] == sorted(set(c for c, _ in fb))
    assert cancelled["status"] == CANCELED and cancelled["result"] == OK
    n = int(re.search(r"cancelled after (\d+) steps", cancelled["message"]).group(1))
    assert 5 <= n < BIG
    assert len(cancelled["feedback"]) >= 5

    msgs, _ = read_probe(out)
    first, *rest = runs(msgs[topics.JOINT_STATES.name])
    assert [stamp_ns(m) for m in first] == [k * 1_000_000 for k in range(1 + 10 + 20 + n)]
    (second,) = rest  # STOPPED: back to t = 0, then played until quitting
    res = solver.simulate(params.load("1rpr"), (max(len(first), len(second)) - 1) / RATE,
                          RATE)
    offline = res.x[:, list(Layout(res.manipulator.n, res.manipulator.r).joints)]
    np.testing.assert_array_equal(positions(first), offline[:len(first)])
    np.testing.assert_array_equal(positions(second), offline[:len(second)])
