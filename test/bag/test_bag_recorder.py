"""recorder_node and replay as real processes on a private localhost DDS domain."""
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic

from integration.harness import assert_clean_exit
from publisher import RECORDED
from rpr_flex_ros.bag import recover
from rpr_flex_ros.bag.reader import Bag

pytestmark = pytest.mark.ros  # real recorder, publisher and pipeline processes

N = 1000  # samples per topic at 1 kHz


def record(procs, path, count=N, **params):
    """Recorder + test publisher; SIGINT once every sample is acknowledged by the recorder's
    readers (the publisher waits for that) and written to disk -> recorder's exit code."""
    rec = procs.recorder(path, **params)
    pub = procs.publisher(count)
    assert_clean_exit(pub)
    assert pub.stderr.split() == ["started", str(count)]
    wait_on_disk(path, count)
    return interrupt(rec)


def interrupt(proc):
    """SIGINT (a clean stop) -> (exit code, stderr)."""
    proc.signal(signal.SIGINT)
    return proc.wait(), proc.stderr


def wait_on_disk(path, count):
    """Until the recorder's periodic flushes have put count samples of each topic on disk
    (a hang guard of two minutes, not a measurement)."""
    deadline = time.monotonic() + 120
    while min(_on_disk(path).values()) < count:
        assert time.monotonic() < deadline, f"on disk: {_on_disk(path)}"
        time.sleep(0.05)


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


def _on_disk(path) -> dict:
    scan = recover.scan(path) if path.exists() else None
    return {t: scan.counts.get(t, 0) if scan else 0 for t in RECORDED}


def test_sigkill_keeps_what_was_flushed_and_recovers(procs, tmp_path):
    # No sleep-then-kill: the kill comes once the running recorder's periodic flushes
    # (flush_period 0.5 s) have put over a second of samples on disk, however slow the
    # machine; everything on disk before the kill must be recovered, gap-free. (How much a
    # kill loses in wall time, ~0.75 s, is a timing figure: see the README.)
    path = tmp_path / "killed.mcap"
    rec = procs.recorder(path, flush_period=0.5)
    pub = procs.publisher(10000)  # 10 s at 1 kHz: still running when the kill comes
    pub.wait_for_line("^started$")
    deadline = time.monotonic() + 120  # a hang guard only: the loop ends on the counts
    while min((before := _on_disk(path)).values()) <= 1000:
        assert pub.popen.poll() is None, "the publisher finished before a second was flushed"
        assert time.monotonic() < deadline, f"flushed so far: {before}"
        time.sleep(0.05)
    killed_ns = time.time_ns()
    rec.signal(signal.SIGKILL)
    rec.wait(timeout=10)
    pub.wait()
    scan = recover.scan(path)
    assert not scan.complete
    assert all(scan.counts[t] >= before[t] for t in RECORDED), (before, scan.counts)
    print(f"\nSIGKILL lost the last {(killed_ns - scan.last_ns) * 1e-9:.2f} s (wall)")
    out = subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", "bag", "check", str(path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "TRUNCATED" in out.stdout and "recovered" in out.stdout
    with Bag(tmp_path / "killed.recovered.mcap") as bag:
        assert bag.counts == scan.counts
        for topic in RECORDED:
            stamps = [r.publish_time for r in bag.raw([topic])]
            assert stamps == [k * 1_000_000 for k in range(len(stamps))]  # a gap-free prefix


def test_replayed_bag_rerecorded_has_equal_payloads(procs, recorded, tmp_path):
    # Payloads only: receive times depend on the machine's load (see the pacing test below).
    again = tmp_path / "again.mcap"
    rec = procs.recorder(again)
    rep = procs.start("rpr-flex", "replay", str(recorded), "--rate", "0.5",
                      "--wait-for-subscribers", "1")
    assert_clean_exit(rep)
    wait_on_disk(again, N)
    code, err = interrupt(rec)
    assert code == 0, err
    with Bag(recorded) as a, Bag(again) as b:
        for topic in RECORDED:
            assert [r.data for r in a.raw([topic])] == [r.data for r in b.raw([topic])], topic


class _Clock:
    """time for nodes.replay: monotonic() is a number that only sleep() advances."""

    def __init__(self):
        self.now = 0.0

    def monotonic(self):
        return self.now

    def sleep(self, seconds):
        self.now += max(seconds, 0.0)


def test_replay_sends_each_message_at_its_log_time_over_rate(recorded, monkeypatch):
    # The pacing itself, without the machine's speed: on a clock that only sleeping moves,
    # message k goes out exactly (log_time_k - log_time_0) / rate after the first.
    from rclpy.publisher import Publisher
    from rpr_flex_ros.nodes import replay
    clock, sent = _Clock(), []
    monkeypatch.setattr(replay, "time", clock)
    publish = Publisher.publish
    monkeypatch.setattr(Publisher, "publish",
                        lambda self, msg: (sent.append((self.topic_name, clock.now)),
                                           publish(self, msg)))
    assert replay.replay(recorded, rate=0.5) == 3 * N
    with Bag(recorded) as bag:
        logs = [r.log_time for r in bag.raw(RECORDED)]
    expected = [(t - logs[0]) * 1e-9 / 0.5 for t in logs]
    times = [t for topic, t in sent if topic in RECORDED]  # not the node's own /rosout
    assert times == pytest.approx(expected, abs=1e-9)


def test_unwritable_output_is_a_clear_startup_error(procs, tmp_path):
    rec = procs.recorder(tmp_path / "missing" / "x.mcap")
    assert_clean_exit(rec, 2)
    assert "does not exist" in rec.stderr


def test_existing_bag_is_not_overwritten(procs, tmp_path):
    path = tmp_path / "keep.mcap"
    path.write_bytes(b"old")
    rec = procs.recorder(path)
    assert_clean_exit(rec, 2)
    assert "already exists" in rec.stderr
    assert path.read_bytes() == b"old"
