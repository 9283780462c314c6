"""A bag recorded from the real pipeline (recorder, trajectory, simulator processes): every
sample present, and its analysis equal to the offline model on the same grid."""
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from rpr_flex_ros import topics
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.commands import demo
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import simulate
from rpr_flex_ros.nodes import messages
from rpr_flex_ros.ros_env import ros_env as environment
from rpr_flex_ros.study import analysis, paper

pytestmark = pytest.mark.ros  # real recorder, publisher and pipeline processes


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """The demo's recording of the 1-RPR study window (recorder, trajectory, simulator)."""
    tmp = tmp_path_factory.mktemp("pipeline_bag")
    path = tmp / "1rpr.mcap"
    with open(tmp / "nodes.log", "w") as log:
        demo.record("1rpr", path, params.load("1rpr").study.window, 1.0,
                    environment(log_dir=tmp / "roslog"), log)
    return path


def test_recorded_run_equals_offline_model(bag):
    m = params.load("1rpr")
    window = m.study.window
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
    want = paper.result_metrics(simulate(m, window, rate=demo.RATE), window)
    assert got["samples"] == want["samples"] == samples and got["samples_missing"] == 0
    # The bound is 1e-6 m; the pipeline is bit-reproducible, so 1e-9 m holds.
    for key in ("max_deviation_mm", "mean_deviation_mm", "rms_deviation_mm",
                "max_tip_deflection_mm"):
        assert got[key] * 1e-3 == pytest.approx(want[key] * 1e-3, abs=1e-9), key
    for key in ("peak_actuator_force_N", "peak_actuator_torque_Nm", "peak_platform_torque_Nm"):
        assert got[key] == pytest.approx(want[key], rel=1e-9), key


def test_an_independent_rosbag2_reader_opens_the_bag(bag):
    # rosbags (its own MCAP and CDR code, no rclpy, no mcap package) opens the file as
    # rosbag2 does and, starting from an empty type store, decodes every message with the
    # definitions stored in the bag: same topics, types, counts and values as our reader.
    with Bag(bag) as ours:
        counts, types = ours.counts, ours.topics
        poses = [(r.publish_time, m.pose.position.x, m.pose.position.y)
                 for r, m in ours.decoded([topics.PLATFORM_POSE.name])]
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == types
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        got = {c.topic: [] for c in reader.connections}
        for conn, _, raw in reader.messages():
            got[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    assert {t: len(v) for t, v in got.items()} == counts
    theirs = [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.pose.position.x,
               m.pose.position.y) for m in got[topics.PLATFORM_POSE.name]]
    assert theirs == poses  # bit for bit, stamps = publish_time
