"""A bag recorded from the real pipeline (recorder, trajectory, simulator processes): every
sample present, and its analysis equal to the offline model on the same grid."""
import pytest

from rpr_flex_ros import study, topics
from rpr_flex_ros.bag import analysis
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.commands import demo
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import simulate
from rpr_flex_ros.nodes import messages


def test_recorded_run_equals_offline_model(ros_env, tmp_path):
    m = params.load("1rpr")
    window = m.study.window
    bag = tmp_path / "1rpr.mcap"
    with open(tmp_path / "nodes.log", "w") as log:
        demo.record("1rpr", bag, window, 1.0, ros_env, log)
    samples = round(window * demo.RATE) + 1  # t = 0, 1 ms, ..., 100 ms
    with Bag(bag) as b:
        counts = b.counts
    for t in (topics.CLOCK, topics.JOINT_STATES, topics.MODAL_STATES, topics.TIP_DEFLECTION,
              topics.PLATFORM_POSE, topics.REFERENCE_POSE):
        assert counts[t.name] == samples, (t.name, counts)  # the gate: no sample missed
    with Bag(bag) as b:  # the previews: none missed, from t = 0 to the end of the run
        spans = [messages.command_samples(msg)[0][[0, -1]]
                 for _, msg in b.decoded([topics.ACTUATOR_COMMAND.name])]
    assert spans[0][0] == 0 and spans[-1][1] >= messages.sample_ns(samples - 1, demo.RATE)
    assert all(nxt[0] <= prev[1] for prev, nxt in zip(spans, spans[1:])), spans
    _, results = analysis.analyze([bag])
    got = results["1rpr"]
    want = study.result_metrics(simulate(m, window, rate=demo.RATE), window)
    assert got["samples"] == want["samples"] == samples and got["samples_missing"] == 0
    # The bound is 1e-6 m; the pipeline is bit-reproducible, so 1e-9 m holds.
    for key in ("max_deviation_mm", "mean_deviation_mm", "rms_deviation_mm",
                "max_tip_deflection_mm"):
        assert got[key] * 1e-3 == pytest.approx(want[key] * 1e-3, abs=1e-9), key
    for key in ("peak_actuator_force_N", "peak_actuator_torque_Nm", "peak_platform_torque_Nm"):
        assert got[key] == pytest.approx(want[key], rel=1e-9), key
