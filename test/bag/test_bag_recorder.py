"""recorder_node and replay as real processes on a private localhost DDS domain."""
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic

from conftest import RECORDED
from rpr_flex_ros.bag import recover
from rpr_flex_ros.bag.reader import Bag

N = 1000  # samples per topic at 1 kHz


def record(procs, path, count=N, **params):
    """Recorder + test publisher; SIGINT once the publisher is done -> recorder's exit code."""
    rec = procs.recorder(path, **params)
    pub = procs.publisher(count)
    out, err = pub.communicate(timeout=60)
    assert pub.returncode == 0, err
    assert out.split() == ["started", str(count)]
    code, _, err = procs.interrupt(rec)
    return code, err


@pytest.fixture
def recorded(procs, tmp_path):
    path = tmp_path / "run.mcap"
    code, err = record(procs, path, manipulator="1rpr")
    assert code == 0, err
    return path


def test_round_trip_every_message_decodes(recorded):
    # No drops at 1 kHz: every published sample is in the bag, decodable from its schema.
    with Bag(recorded) as bag:
        assert bag.counts == {t: N for t in RECORDED}
        decoded = list(bag.decoded())
        pkg = bag.package()
    assert len(decoded) == 3 * N
    for topic in RECORDED:
        stamps = [r.publish_time for r, _ in decoded if r.topic == topic]
        assert stamps == [k * 1_000_000 for k in range(N)]  # k / 1 kHz, in order, none lost
    logs = [r.log_time for r, _ in decoded]
    assert logs == sorted(logs)
    poses = [ros.pose.position.x for r, ros in decoded if r.topic == "/rpr/platform_pose"]
    assert poses == [1e-3 * k for k in range(N)]  # payload bytes untouched
    assert pkg["manipulator"] == "1rpr" and pkg["parameters"]["driven_chain"] == 1


def test_bag_follows_rosbag2_conventions(recorded):
    with open(recorded, "rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    for ch in summary.channels.values():
        sch = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "cdr" and sch.encoding == "ros2msg"
        assert sch.name in generate_dynamic(sch.name, sch.data.decode())
        assert "reliability: reliable" in ch.metadata["offered_qos_profiles"]
        assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
    assert "ros_distro: jazzy" in meta["rosbag2"]["serialized_metadata"]


def test_sigkill_loses_at_most_one_second_and_recovers(procs, tmp_path):
    # flush_period 0.5 s, flushed by a timer every 0.25 s: what was received more than
    # ~0.75 s before the kill is on disk. Measured on the recovered file's receive times
    # (wall clock), so the publisher's own pace does not matter; the bound is 1 s.
    path = tmp_path / "killed.mcap"
    rec = procs.recorder(path, flush_period=0.5)
    pub = procs.publisher(5000)
    assert pub.stdout.readline().strip() == "started"
    time.sleep(2.5)
    killed_ns = time.time_ns()
    rec.send_signal(signal.SIGKILL)
    rec.wait(timeout=10)
    pub.wait(timeout=60)
    scan = recover.scan(path)
    assert not scan.complete
    assert killed_ns - scan.last_ns < 1.0e9, (killed_ns - scan.last_ns) * 1e-9
    assert min(scan.counts[t] for t in RECORDED) > 1000  # over a second of samples kept
    out = subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", "bag", "check", str(path)],
                         capture_output=True, text=True, env=procs.env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "TRUNCATED" in out.stdout and "recovered" in out.stdout
    with Bag(tmp_path / "killed.recovered.mcap") as bag:
        assert bag.counts == scan.counts
        for topic in RECORDED:
            stamps = [r.publish_time for r in bag.raw([topic])]
            assert stamps == [k * 1_000_000 for k in range(len(stamps))]  # a gap-free prefix


def test_replayed_bag_rerecorded_has_equal_payloads(procs, recorded, tmp_path):
    # At --rate 0.5 the 1 s of recorded receive times replays in about 2 s (slower, so the
    # recorder's own throughput does not stretch the times).
    again = tmp_path / "again.mcap"
    rec = procs.recorder(again)
    rep = procs.start("-m", "rpr_flex_ros.cli", "replay", recorded, "--rate", "0.5",
                      "--wait-for-subscribers", "1")
    _, err = rep.communicate(timeout=60)
    assert rep.returncode == 0, err
    code, _, err = procs.interrupt(rec)
    assert code == 0, err
    with Bag(recorded) as a, Bag(again) as b:
        for topic in RECORDED:
            assert [r.data for r in a.raw([topic])] == [r.data for r in b.raw([topic])], topic
        spans = [(s.statistics.message_end_time - s.statistics.message_start_time) * 1e-9
                 for s in (a.summary, b.summary)]
    assert spans[1] == pytest.approx(spans[0] / 0.5, abs=0.1), spans  # 0.1 s: jitter


def test_unwritable_output_is_a_clear_startup_error(procs, tmp_path):
    rec = procs.recorder(tmp_path / "missing" / "x.mcap")
    _, err = rec.communicate(timeout=30)
    assert rec.returncode == 2
    assert "does not exist" in err and "Traceback" not in err


def test_existing_bag_is_not_overwritten(procs, tmp_path):
    path = tmp_path / "keep.mcap"
    path.write_bytes(b"old")
    rec = procs.recorder(path)
    _, err = rec.communicate(timeout=30)
    assert rec.returncode == 2 and "already exists" in err
    assert path.read_bytes() == b"old"
