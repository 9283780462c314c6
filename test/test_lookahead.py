"""The look-ahead of a live trajectory change (nodes/lookahead.py) against the run it
foresees: the simulator's stepping of the same plan on the same sample grid, which is what
the node does once the change is accepted. A change that ends that run (issue 19: frequency
30 Hz on the 3-RPR, chain 2 past its stroke) is refused naming the same chain and interval,
one that does not is accepted; the request's samples are the plan's, bounded and checked."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rpr_flex_ros.errors import StrokeError
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import Simulation
from rpr_flex_ros.model.trajectory import Plan
from rpr_flex_ros.nodes import lookahead

RATE = 1000.0  # Hz, the pipeline's default publish rate
NOW = 200      # the simulator's sample when the change is asked (t = 0.2 s)
START = 0.25   # s: the change's blend starts at the end of the preview already sent


def _stepped(m, plan, until: int):
    """The node's run: Simulation.advance sample by sample along plan's drive. -> (the
    Simulation at sample `until`, the StrokeError that ended the run after it, or None)."""
    times = np.arange(0, until + 400) / RATE
    pos, vel, acc = plan.driving(times)
    sim = Simulation(m, drive0=(pos[0], vel[0], acc[0]))
    state = None
    try:
        for k in range(1, len(times)):
            sim.advance(times[k], (pos[k], vel[k], acc[k]))
            if k == until:
                half = len(sim.y) // 2
                state = (sim.y[:half].copy(), sim.y[half:].copy(), sim.drive.copy())
    except StrokeError as exc:
        return state, exc
    return state, None


def _verdict(m, plan, state):
    pos, vel, acc, short = lookahead.samples(plan, NOW, RATE)
    assert short is None  # the blend and one revolution fit in MAX_LOOKAHEAD
    return lookahead.integrate(m, RATE, NOW, *state, pos, vel, acc)


def test_a_change_that_ends_the_run_is_refused_naming_the_chain_and_how_far():
    m = params.load("3rpr")
    plan = Plan(m).changed(START, 0.05, frequency=30.0)
    state, ended = _stepped(m, plan, NOW)
    assert ended is not None and ended.chain == 2  # the run the issue saw end
    reason = _verdict(m, plan, state)
    assert reason is not None and f"chain {ended.chain} would leave its stroke" in reason
    # foreseen in the same sample interval as the run meets it (the look-ahead starts from
    # the state at t = 0.2 s on the same grid: the two differ by the solver's tolerance)
    assert f"after t = {ended.t:.4g} s" in reason
    past = float(reason.split(" mm past")[0].rsplit(", ", 1)[1]) * 1e-3
    assert past > 0 and math.isclose(past, ended.past, rel_tol=0.05)


def test_a_change_the_run_takes_is_accepted():
    m = params.load("3rpr")
    plan = Plan(m).changed(START, 0.05, radius=0.02)
    state, ended = _stepped(m, plan, NOW)
    assert ended is None
    assert _verdict(m, plan, state) is None


def test_the_look_ahead_spans_the_blend_and_one_revolution_at_most_its_cap():
    m = params.load("3rpr")
    plan = Plan(m).changed(START, 0.05, frequency=20.0)
    pos, vel, acc, short = lookahead.samples(plan, NOW, RATE)
    end = START + 0.05 + 1 / 20.0  # 0.35 s
    assert len(pos) == round(end * RATE) - NOW + 1 and short is None
    want = plan.driving(np.arange(NOW, NOW + len(pos)) / RATE)
    for got, w in zip((pos, vel, acc), want):
        assert np.array_equal(got, w)  # the plan's own samples, as the previews carry
    long = Plan(m).changed(START, 5.0, frequency=20.0)  # a 5 s blend: its first second
    pos, *_, short = lookahead.samples(long, NOW, RATE)
    assert len(pos) == lookahead.MAX_LOOKAHEAD * RATE + 1 and short == 5.3


def test_a_look_ahead_out_of_wall_time_is_no_acceptance():
    m = params.load("3rpr")
    plan = Plan(m).changed(START, 0.05, radius=0.02)
    state, _ = _stepped(m, plan, NOW)
    pos, vel, acc, _ = lookahead.samples(plan, NOW, RATE)
    reason = lookahead.integrate(m, RATE, NOW, *state, pos, vel, acc, wall=0.0)
    assert reason is not None and reason.endswith("not checked in time")


def test_the_request_carries_the_samples_and_a_malformed_one_is_refused():
    m = params.load("1rpr")
    pos, vel, acc, _ = lookahead.samples(Plan(m).changed(0.05, 0.05, radius=0.02), 3, RATE)
    req = lookahead.request(3, RATE, "frame", ["rho_1", "theta_1", "phi_p"], pos, vel, acc)
    got = lookahead._fields(req)
    assert got["first_sample"] == 3 and got["joints"] == ["rho_1", "theta_1", "phi_p"]
    assert np.array_equal(np.reshape(got["accelerations"], (-1, 3)), acc)
    req.parameters.pop()
    with pytest.raises(ValueError, match="expected the parameters"):
        lookahead._fields(req)
