"""Bag files without a ROS graph: schema texts, stamps, writer safety, truncation and
recovery, and the analysis of a bag written from an offline model run."""
import math

import pytest
from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

import synthetic
from rpr_flex_ros import topics
from rpr_flex_ros.bag import recover, schema
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.bag.writer import BagWriter
from rpr_flex_ros.errors import BagError
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import simulate
from rpr_flex_ros.study import analysis, paper
from rpr_flex_ros.study.report import table


@pytest.mark.parametrize("topic", topics.ALL, ids=lambda t: t.name)
def test_schema_text_parses_as_ros2msg(topic):
    # Foxglove and mcap_ros2 decode from this text alone: every MSG: section must resolve.
    text = schema.definition(topic.type)
    types = generate_dynamic(topic.type, text)
    assert topic.type in types
    sections = text.count("\nMSG: ")
    assert sections == len({line for line in text.splitlines() if line.startswith("MSG: ")})


def test_schema_layout_is_rosbag2s():
    # rosbag2: root text first, then depth-first dependencies in sorted order, 80 '='.
    text = schema.definition("sensor_msgs/msg/JointState")
    root = schema.msg_text("sensor_msgs", "JointState")
    assert text.startswith(root)
    rest = text[len(root):].split("\n" + "=" * 80 + "\nMSG: ")[1:]
    assert [part.split("\n", 1)[0] for part in rest] == ["std_msgs/Header",
                                                        "builtin_interfaces/Time"]


def test_type_hash_is_the_installed_rihs01():
    h = schema.type_hash("sensor_msgs/msg/JointState")
    assert h.startswith("RIHS01_") and len(h) == 7 + 64


def _t(sec, nsec):
    from builtin_interfaces.msg import Time
    return Time(sec=sec, nanosec=nsec)


@pytest.mark.parametrize("msg,type_name,expected", [
    (Clock(clock=_t(3, 7)), "rosgraph_msgs/msg/Clock", 3_000_000_007),
    (JointState(), "sensor_msgs/msg/JointState", 0),
    (JointTrajectory(), "trajectory_msgs/msg/JointTrajectory", 0),
    (MarkerArray(), "visualization_msgs/msg/MarkerArray", None),
])
def test_stamp_reader_defaults(msg, type_name, expected):
    # header-less or empty messages: the zero stamp, or None for an empty MarkerArray.
    assert schema.stamp_reader(type_name)(serialize_message(msg)) == expected


def test_stamp_reader_reads_header_and_first_marker():
    js = JointState(name=["a"], position=[1.0])
    js.header.stamp = _t(12, 345)
    assert schema.stamp_reader("sensor_msgs/msg/JointState")(serialize_message(js)) == \
        12_000_000_345
    mk = Marker()
    mk.header.stamp = _t(0, 999_000_000)
    arr = MarkerArray(markers=[mk, Marker()])
    assert schema.stamp_reader("visualization_msgs/msg/MarkerArray")(serialize_message(arr)) \
        == 999_000_000


def _small_bag(path, n=300, flush_period=0.0):
    """n JointStates stamped k ms; flush_period 0 = one chunk per message."""
    with BagWriter(path, flush_period=flush_period) as bag:
        ch = bag.add_topic(topics.JOINT_STATES.name, topics.JOINT_STATES.type)
        for k in range(n):
            js = JointState(name=["rho_1"], position=[float(k)])
            js.header.stamp = _t(0, k * 1_000_000)
            bag.write(ch, serialize_message(js), log_time=10**18 + k)


def test_writer_refuses_to_overwrite(tmp_path):
    path = tmp_path / "a.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(BagError, match="already exists"):
        BagWriter(path)
    assert path.read_bytes() == b"precious"


@pytest.mark.parametrize("where", ["missing/a.mcap", "file/a.mcap"])
def test_writer_unwritable_path_fails_at_start(tmp_path, where):
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(BagError, match="does not exist"):
        BagWriter(tmp_path / where)


def test_writer_full_disk_fails_at_start(tmp_path):
    # /dev/full answers every write with ENOSPC: the header write must fail, clearly, at once.
    with pytest.raises(BagError, match="No space left"):
        BagWriter("/dev/full", overwrite=True)
    with pytest.raises(BagError, match="MiB free"):
        BagWriter(tmp_path / "a.mcap", min_free_bytes=2 ** 62)
    assert not (tmp_path / "a.mcap").exists()


def test_complete_bag_reads_back(tmp_path):
    _small_bag(tmp_path / "a.mcap")
    with Bag(tmp_path / "a.mcap") as bag:
        got = [ros.position[0] for _, ros in bag.decoded()]
        meta = bag.metadata()
        publish = [r.publish_time for r in bag.raw()]
    assert got == [float(k) for k in range(300)]
    assert publish == [k * 1_000_000 for k in range(300)]  # publish_time = header stamp
    assert "rosbag2" in meta and "message_count: 300" in meta["rosbag2"]["serialized_metadata"]
    # Every summary offset points to a non-empty group (validators flag empty ones).
    from mcap.records import SummaryOffset
    from mcap.stream_reader import StreamReader
    with open(tmp_path / "a.mcap", "rb") as f:
        offsets = [r for r in StreamReader(f).records if isinstance(r, SummaryOffset)]
    assert len(offsets) >= 4 and all(o.group_length > 0 for o in offsets)


@pytest.mark.parametrize("keep", [0.25, 0.5, 0.9])
def test_truncated_bag_is_reported_and_recovered(tmp_path, keep):
    # Exactly the messages of the chunks that end before the cut survive (one per chunk).
    full = tmp_path / "full.mcap"
    _small_bag(full)
    cut = tmp_path / "cut.mcap"
    data = full.read_bytes()
    size = int(len(data) * keep)
    cut.write_bytes(data[:size])
    with open(full, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    expected = sum(c.chunk_start_offset + c.chunk_length <= size for c in chunks)
    with pytest.raises(BagError, match="bag check"):
        Bag(cut)
    scan = recover.scan(cut)
    assert not scan.complete and scan.error
    assert scan.messages == expected > 0
    recover.recover(cut, tmp_path / "fixed.mcap")
    with open(tmp_path / "fixed.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count == scan.messages
    with Bag(tmp_path / "fixed.mcap") as bag:
        got = [ros.position[0] for _, ros in bag.decoded()]
    assert got == [float(k) for k in range(scan.messages)]


def test_empty_file_has_nothing_to_recover(tmp_path):
    (tmp_path / "e.mcap").write_bytes(b"")
    scan = recover.scan(tmp_path / "e.mcap")
    assert scan.messages == 0 and "empty file" in scan.error
    with pytest.raises(BagError, match="no complete message"):
        recover.recover(tmp_path / "e.mcap", tmp_path / "r.mcap")


@pytest.fixture(scope="module")
def offline_1rpr():
    m = params.load("1rpr")
    return simulate(m, m.study.window, rate=1000.0)


def test_analysis_equals_the_model_figures(tmp_path, offline_1rpr):
    # Same samples, same metrics function: equal to float rounding of the stamps (1e-12).
    synthetic.write(tmp_path / "1rpr.mcap", offline_1rpr, "1rpr")
    _, results = analysis.analyze([tmp_path / "1rpr.mcap"])
    got = results["1rpr"]
    want = paper.result_metrics(offline_1rpr, 0.1)
    for key in ("max_deviation_mm", "mean_deviation_mm", "rms_deviation_mm",
                "max_tip_deflection_mm", "peak_actuator_force_N", "peak_actuator_torque_Nm",
                "peak_platform_torque_Nm"):
        assert got[key] == pytest.approx(want[key], rel=1e-9, abs=1e-12), key
    assert got["samples"] == want["samples"] == 101 and got["samples_missing"] == 0


def test_bags_without_the_phi_p_joint_still_analyse(tmp_path, offline_1rpr):
    # Bags recorded before phi_p joined /rpr/joint_states: the platform torque is unknown
    # (NaN, "n/a" in the report), every other figure is the model's.
    synthetic.write(tmp_path / "1rpr.mcap", offline_1rpr, "1rpr", platform_joint=False)
    got = analysis.analyze([tmp_path / "1rpr.mcap"])[1]["1rpr"]
    want = paper.result_metrics(offline_1rpr, 0.1)
    assert math.isnan(got["peak_platform_torque_Nm"])
    assert got["peak_actuator_torque_Nm"] == pytest.approx(want["peak_actuator_torque_Nm"],
                                                           rel=1e-9)


def test_a_bag_with_a_reset_is_analysed_as_two_runs(tmp_path, offline_1rpr):
    # A simulator reset restarts every stamp at t = 0 in the same bag: analyze splits there
    # (keys 1rpr#1, 1rpr#2), each run's figures its own model run's. Merged by stamp the
    # second run's 31 samples would overwrite the first run's first 31.
    short = simulate(params.load("1rpr"), 0.03, rate=1000.0)
    synthetic.write(tmp_path / "1rpr.mcap", offline_1rpr, "1rpr", then=(short,))
    runs, results = analysis.analyze([tmp_path / "1rpr.mcap"])
    assert [r.label.rsplit(" (", 1)[1] for r in runs] == ["run 1)", "run 2)"]
    assert sorted(results) == ["1rpr#1", "1rpr#2"]
    for key, res in (("1rpr#1", offline_1rpr), ("1rpr#2", short)):
        want = paper.result_metrics(res, 0.1)
        got = results[key]
        # run 2 stopped at 30 ms: figured over what it has, `samples` says how many, and
        # no sample is missing between its first and last
        assert got["samples"] == len(res.t) and got["samples_missing"] == 0, key
        assert got["max_deviation_mm"] == pytest.approx(want["max_deviation_mm"], rel=1e-9)


def test_a_run_without_reference_is_figured_but_for_the_deviation(tmp_path, offline_1rpr):
    # a run of one's own controller without a trajectory node records no reference: the
    # tip deflections and efforts are figured (the model's own, as with one), the
    # deviation is n/a, and a warning says why and where a reference comes from
    synthetic.write(tmp_path / "noref.mcap", offline_1rpr, "1rpr",
                    skip=(topics.REFERENCE_POSE.name,))
    _, results = analysis.analyze([tmp_path / "noref.mcap"])
    got, want = results["1rpr"], paper.result_metrics(offline_1rpr, 0.1)
    for key in ("max_tip_deflection_mm", "peak_actuator_force_N", "peak_actuator_torque_Nm"):
        assert got[key] == pytest.approx(want[key], rel=1e-12), key
    assert got["samples"] == want["samples"] and got["samples_missing"] == 0
    assert all(math.isnan(got[k]) for k in ("max_deviation_mm", "mean_deviation_mm"))
    (warning,) = got["warnings"]
    assert "no /rpr/reference_pose recorded, so no deviation figures (n/a)" in warning
    assert "| 1rpr | n/a |" in table(results)


def test_analysis_of_an_empty_bag_is_a_clear_error(tmp_path):
    BagWriter(tmp_path / "empty.mcap").finish()
    with pytest.raises(BagError, match="no messages on /rpr/platform_pose"):
        analysis.analyze([tmp_path / "empty.mcap"])


@pytest.mark.slow  # draws every figure (matplotlib)
def test_analyze_command_writes_json_report_and_figures(tmp_path, offline_1rpr, capsys):
    import json
    from rpr_flex_ros import cli
    bag = tmp_path / "1rpr.mcap"
    synthetic.write(bag, offline_1rpr, "1rpr", platform_joint=False)  # an older bag
    report = tmp_path / "out" / "report.md"
    assert cli.main(["analyze", str(bag), "--format", "json", "--report", str(report)]) == 0
    got = json.loads(capsys.readouterr().out)["1rpr"]
    want = paper.result_metrics(offline_1rpr, 0.1)
    assert got["max_deviation_mm"] == pytest.approx(want["max_deviation_mm"], rel=1e-9)
    assert got["peak_platform_torque_Nm"] is None  # unknown: NaN -> null, valid JSON
    text = report.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| 1rpr |"))
    # the measured maximum (4 decimals) beside the paper's 8.474 mm, in the same row
    assert f"| {got['max_deviation_mm']:.4f} | 8.474 |" in row
    pngs = sorted(p.name for p in report.parent.glob("*.png"))
    assert pngs == ["fig04_workspace.png", "fig07_rho1.png", "fig08_theta1.png",
                    "fig09_tip1.png", "fig10_path.png", "fig11_deviation.png"]
    assert all((report.parent / p).stat().st_size > 10_000 for p in pngs)  # drawn, not blank
    assert all(f"]({p})" in text for p in pngs)


def test_analyze_truncated_bag_exits_2_with_one_line(tmp_path, capsys):
    from rpr_flex_ros import cli
    _small_bag(tmp_path / "a.mcap")
    data = (tmp_path / "a.mcap").read_bytes()
    (tmp_path / "a.mcap").write_bytes(data[:len(data) // 2])
    assert cli.main(["analyze", str(tmp_path / "a.mcap")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rpr-flex bag check" in err[0]


def test_the_papers_figures_stand_only_beside_the_papers_study(tmp_path, offline_1rpr):
    # the paper's 8.474 mm belongs to the 1-RPR on the Eq 22 circle at 10 Hz over 100 ms; a
    # 5 Hz run recorded as 1rpr must not be printed beside it (issue 11, class 6)
    slow = simulate(params.load("1rpr", {"trajectory.frequency": 5.0}), 0.1, rate=1000.0)
    synthetic.write(tmp_path / "paper.mcap", offline_1rpr, "1rpr")
    synthetic.write(tmp_path / "slow.mcap", slow, "1rpr")
    _, results = analysis.analyze([tmp_path / "paper.mcap", tmp_path / "slow.mcap"])
    # both are 1rpr: each row names its file
    ours, theirs = "1rpr (paper.mcap)", "1rpr (slow.mcap)"
    assert results[ours]["paper_max_deviation_mm"] == paper.PAPER["1rpr"]["max_deviation_mm"]
    assert results[theirs]["paper_max_deviation_mm"] is None
    rows = {line.split(" | ")[0].strip("| "): line.split(" | ") for line in
            table(results).splitlines()[2:] if line.startswith("|")}
    assert rows[ours][2] == f"{paper.PAPER['1rpr']['max_deviation_mm']:.3f}"
    assert rows[theirs][2] == rows[theirs][4] == "-"
