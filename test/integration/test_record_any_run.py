"""Recording any run, not only the trajectory node's (issue 19): a run without a trajectory
node records at once (the recorder's gate waits only for the peers the simulator listens
to: gate_timeout is an hour here, so a wait for it would time the test out) and analyses as
one run. The simulator's own reference (reference_source internal) is on the bag, so the
figures are the offline model's; a closed loop of one's own controller (controller_node,
lockstep) without a reference is figured but for the deviation, and says so."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.study import paper

from .harness import assert_clean_exit

DURATION, RATE = 0.05, 1000.0
SAMPLES = round(DURATION * RATE) + 1
HOUR = 3600.0  # s: a gate_timeout no test waits for
# the bag holds the simulator's float64 samples; the figures differ from the offline run's
# by summation order only (the lockstep closed loop and the stepped run are bit-identical)
TOL = 1e-12


def _record(launch, tmp_path, manipulator: str, simulator: dict, controller: dict | None,
            effort: bool = False):
    bag = tmp_path / "run.mcap"
    rec = launch("recorder_node", output=str(bag), manipulator=manipulator,
                 gate_timeout=HOUR,
                 **({"overrides": ["actuation.mode=effort"], "sync": "lockstep",
                     "law": controller["law"]} if effort else {}))
    ctl = launch("controller_node", manipulator=manipulator, **controller) if controller \
        else None
    sim = launch("simulator_node", manipulator=manipulator, duration=DURATION,
                 real_time_factor=0.0, wait_for_subscribers=1, **simulator)
    assert_clean_exit(sim)
    for proc in (p for p in (ctl, rec) if p is not None):
        proc.signal()
        assert_clean_exit(proc)
    assert "no publisher yet" not in rec.stderr  # nothing awaited in vain
    done = subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", "analyze", "--format",
                           "json", str(bag)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    (figures,) = json.loads(done.stdout).values()  # one run
    assert figures["samples"] == SAMPLES and figures["samples_missing"] == 0
    return bag, figures, done.stderr


def test_the_simulators_own_reference_is_recorded_and_analysed(launch, tmp_path):
    bag, got, warnings = _record(launch, tmp_path, "1rpr", {"reference_source": "internal"},
                                 None)
    with Bag(bag) as b:
        counts = b.counts
    assert counts[topics.REFERENCE_POSE.name] == SAMPLES
    assert topics.ACTUATOR_COMMAND.name not in counts  # no trajectory node
    want = paper.result_metrics(solver.simulate(params.load("1rpr"), DURATION, RATE), 0.1)
    for key in ("max_deviation_mm", "mean_deviation_mm", "max_tip_deflection_mm"):
        assert got[key] * 1e-3 == pytest.approx(want[key] * 1e-3, abs=TOL), key
    assert "warning" not in warnings


def test_ones_own_controller_without_a_trajectory_node_records_at_once(launch, tmp_path):
    bag, got, warnings = _record(launch, tmp_path, "1rpr",
                                 {"actuation": "effort", "sync": "lockstep"}, {"law": "pd"},
                                 effort=True)
    m = params.load("1rpr", {"actuation.mode": "effort"})
    res = closed_loop(m, "pd", DURATION, RATE)
    tip = float(abs(res.tip_deflection[:, 0]).max())
    assert got["max_tip_deflection_mm"] * 1e-3 == pytest.approx(tip, abs=TOL)
    assert got["closed_loop"]["whole"]["peak_effort"]["rho_1"] == pytest.approx(
        float(abs(res.effort[:, 0]).max()), rel=1e-12)
    assert got["max_deviation_mm"] is None  # no reference: n/a, and said why
    assert "no /rpr/reference_pose recorded, so no deviation figures (n/a)" in warnings
    assert not math.isnan(got["closed_loop"]["whole"]["max_tip_deflection_mm"])
