"""Class 3 of issue 11: a damaged bag is detected on every read (analyze, replay, bag check,
recovery), named by file and chunk, never analysed silently; recovery keeps only verified
chunks. Every single-byte flip of a bag our writer made must be refused: its chunks, data
section and summary are each sealed by a CRC."""
import random
import struct
import zlib
from pathlib import Path

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap.well_known import MessageEncoding, Profile
from mcap.writer import Writer

import synthetic
from rpr_flex_ros import cli, topics
from rpr_flex_ros.bag import recover
from rpr_flex_ros.study import analysis
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.bag.writer import PACKAGE_RECORD, BagWriter, package_metadata
from rpr_flex_ros.errors import BagError
from rpr_flex_ros.nodes.replay import replay

REPO_BAG = Path(__file__).parents[2] / "bags" / "3rpr.mcap"


def _chunks(path):
    """(chunk index, messages in it) of an intact bag, read by mcap's own reader."""
    with open(path, "rb") as f:
        out = []
        for c in make_reader(f).get_summary().chunk_indexes:
            f.seek(c.chunk_start_offset + 1 + 8)  # past the opcode and the record length
            chunk = Chunk.read(ReadDataStream(f))
            out.append((c, sum(isinstance(r, Message) for r in breakup_chunk(chunk))))
        return out


def _flip(src: Path, dst: Path, offset: int, mask: int = 0x5A) -> Path:
    data = bytearray(src.read_bytes())
    data[offset] ^= mask
    dst.write_bytes(bytes(data))
    return dst


def test_issue_example_flip_in_the_committed_3rpr_bag_is_refused(tmp_path, one_line):
    # bags/3rpr.mcap ^0x5A at byte 8271 gave a max deviation of 7.7166 mm (exit 0) instead of
    # 9.9998; the byte lies in a chunk, whose CRC no longer matches.
    if not REPO_BAG.exists():
        pytest.skip("bags/3rpr.mcap is not in this checkout")
    bad = _flip(REPO_BAG, tmp_path / "3rpr.mcap", 8271)
    chunk = next(c for c, _ in _chunks(REPO_BAG)
                 if c.chunk_start_offset <= 8271 < c.chunk_start_offset + c.chunk_length)
    assert cli.main(["analyze", str(bad)]) == 2
    line = one_line()
    assert str(bad) in line and f"chunk at byte {chunk.chunk_start_offset}" in line
    assert "CRC" in line


def test_every_chunk_flip_is_named_and_recovery_keeps_the_others(tmp_path, good_bag, capsys):
    chunks = _chunks(good_bag)
    assert len(chunks) >= 4  # the fixture's small chunks: several to damage one at a time
    total = sum(n for _, n in chunks)
    for k, (c, count) in enumerate(chunks):
        bad = _flip(good_bag, tmp_path / f"bad{k}.mcap",
                    c.chunk_start_offset + c.chunk_length // 2)
        with pytest.raises(BagError, match=f"chunk at byte {c.chunk_start_offset} "):
            Bag(bad)
        scan = recover.scan(bad)
        assert [f.offset for f in scan.faults] == [c.chunk_start_offset]
        assert (scan.faults[0].start_ns, scan.faults[0].end_ns) == (c.message_start_time,
                                                                    c.message_end_time)
        out = tmp_path / f"fixed{k}.mcap"
        assert cli.main(["bag", "check", str(bad), "-o", str(out)]) == 0
        report = capsys.readouterr().out
        assert "DAMAGED" in report and f"chunk at byte {c.chunk_start_offset}" in report
        with Bag(out) as fixed:  # complete, verified, exactly the other chunks' messages
            assert sum(fixed.counts.values()) == total - count


def test_a_flipped_data_end_opcode_is_refused(tmp_path, good_bag):
    # A reader skips a record of unknown opcode: with DataEnd's opcode flipped the data
    # section's CRC was never checked and the bag read as intact (CI hit it once: the
    # sampled offsets move with the bag's size, which CDR padding changes run to run).
    data = good_bag.read_bytes()
    # the Footer (opcode, length, summary_start, summary_offset_start, summary_crc) before
    # the closing magic (8 bytes)
    opcode, _, summary_start, _, _ = struct.unpack("<BQQQI", data[-8 - 29:-8])
    data_end = summary_start - (1 + 8 + 4)  # DataEnd: opcode, length, data_section_crc
    assert (opcode, data[data_end]) == (0x02, 0x0F)  # Footer; DataEnd just before the summary
    bad = _flip(good_bag, tmp_path / "bad.mcap", data_end)
    with pytest.raises(BagError, match=r"is damaged: no DataEnd record before the summary"):
        Bag(bad)
    out = tmp_path / "fixed.mcap"
    assert cli.main(["bag", "check", str(bad), "-o", str(out)]) == 0
    with Bag(out) as fixed, Bag(good_bag) as good:  # every chunk verified: nothing lost
        assert fixed.counts == good.counts


def _offsets(size: int, samples: int = 150) -> list[int]:
    """Spread over the file plus every byte of its last 120 (DataEnd, summary tail, footer,
    closing magic) and of its first 48 (magic, header)."""
    spread = sorted(random.Random(11).sample(range(size), samples))
    return sorted(set(spread) | set(range(48)) | set(range(size - 120, size)))


def test_every_single_byte_flip_is_refused(tmp_path, good_bag):
    # Chunk CRCs cover the messages, the data section CRC every other record before the
    # summary, the summary CRC the summary and the footer's fields: nothing is unsealed.
    size = good_bag.stat().st_size
    passed = []
    for offset in _offsets(size):
        bad = _flip(good_bag, tmp_path / "bad.mcap", offset)
        try:
            Bag(bad).close()
        except BagError as exc:
            assert str(bad) in str(exc) and "\n" not in str(exc)
        else:
            passed.append(offset)
    assert passed == []


def _foreign_mcap(path: Path, profile: str = "", encoding: str = MessageEncoding.JSON):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile=profile, library="someone else")
        sid = w.register_schema("pose", "jsonschema", b"{}")
        cid = w.register_channel(topics.PLATFORM_POSE.name, encoding, sid)
        w.add_message(cid, log_time=1, data=b'{"x": 1}', publish_time=1)
        w.finish()


def _bad_metadata(parameters: str):
    def make(path, res):
        synthetic.write(path, res, "1rpr")
        data = path.read_bytes()  # rewrite the package record through a fresh writer
        with BagWriter(path, overwrite=True) as bag:
            bag.add_metadata(PACKAGE_RECORD, {**package_metadata("1rpr"),
                                              "parameters": parameters})
            ch = {}
            with Bag(_tmp_copy(path, data)) as old:
                for raw in old.raw():
                    if raw.topic not in ch:
                        ch[raw.topic] = bag.add_topic(raw.topic, raw.type)
                    bag.write(ch[raw.topic], raw.data, raw.log_time, raw.publish_time)
    return make


def _tmp_copy(path: Path, data: bytes) -> Path:
    copy = path.with_name("orig-" + path.name)
    copy.write_bytes(data)
    return copy


def _zstd_corrupt(path, res):
    # The first chunk's zstd frame magic overwritten: decompression fails before any CRC.
    synthetic.write(path, res, "1rpr", chunk_size=8192)
    c = _chunks(path)[0][0]
    data = bytearray(path.read_bytes())
    at = data.index(b"\x28\xb5\x2f\xfd", c.chunk_start_offset)
    data[at:at + 4] = b"\x00\x00\x00\x00"
    path.write_bytes(bytes(data))


def _wrong_type(path, res):
    with BagWriter(path) as bag:
        bag.add_metadata(PACKAGE_RECORD, package_metadata("1rpr", res.manipulator.to_dict()))
        from rclpy.serialization import serialize_message
        from std_msgs.msg import String
        for name in (topics.PLATFORM_POSE.name, topics.REFERENCE_POSE.name):
            ch = bag.add_topic(name, "std_msgs/msg/String")
            bag.write(ch, serialize_message(String(data="x")), log_time=1)


HOSTILE = {
    "empty file": (lambda p, r: p.write_bytes(b""), "empty file"),
    "random bytes (5)": (lambda p, r: p.write_bytes(random.Random(1).randbytes(5)),
                         "not an MCAP file"),
    "random bytes (4 KiB)": (lambda p, r: p.write_bytes(random.Random(2).randbytes(4096)),
                             "not an MCAP file"),
    "random bytes after the magic": (
        lambda p, r: p.write_bytes(b"\x89MCAP0\r\n" + random.Random(3).randbytes(4096)),
        "unreadable record"),
    "only the magic": (lambda p, r: p.write_bytes(b"\x89MCAP0\r\n" * 2), "complete"),
    "a directory": (lambda p, r: p.mkdir(), "is a directory"),
    "a zstd-corrupt chunk": (_zstd_corrupt, "ZstdError"),
    "a foreign MCAP (no profile, json)": (lambda p, r: _foreign_mcap(p), "not a ROS 2 bag"),
    "a ros2-profile MCAP with json messages": (
        lambda p, r: _foreign_mcap(p, Profile.ROS2), "not a ROS 2 bag"),
    "metadata parameters not JSON": (_bad_metadata("{not json"), "not valid JSON"),
    "metadata parameters a JSON list": (_bad_metadata("[1, 2]"), "JSON object"),
    "metadata parameters 40000 levels deep": (_bad_metadata("[" * 40000 + "]" * 40000),
                                              "parameters"),
    "metadata parameters an invalid manipulator": (
        _bad_metadata('{"name": "x", "link": 5}'), "invalid"),
    "pose topic of a foreign type": (_wrong_type, "expected geometry_msgs/msg/PoseStamped"),
}


ANALYSIS_ONLY = ("metadata parameters an invalid manipulator", "pose topic of a foreign type")


@pytest.mark.parametrize("case", HOSTILE)
def test_hostile_bag_exits_2_with_one_line_naming_the_file(tmp_path, offline_1rpr, case,
                                                          one_line):
    make, words = HOSTILE[case]
    path = tmp_path / "x.mcap"
    make(path, offline_1rpr)
    assert cli.main(["analyze", str(path)]) == 2
    line = one_line()
    assert str(path) in line and words in line, line
    if case not in ANALYSIS_ONLY:  # a file replay cannot trust either
        with pytest.raises(BagError, match=words):
            replay(path)  # refused before any ROS node exists


@pytest.mark.parametrize("case", [c for c in HOSTILE if "metadata" not in c
                                  and "type" not in c])
def test_bag_check_of_an_unusable_file_exits_2_with_one_line(tmp_path, offline_1rpr, case,
                                                             one_line):
    make, _ = HOSTILE[case]
    path = tmp_path / "x.mcap"
    make(path, offline_1rpr)
    code = cli.main(["bag", "check", str(path), "-o", str(tmp_path / "r.mcap")])
    if case == "a zstd-corrupt chunk":  # the other chunks are verified and recovered
        assert code == 0
        with Bag(tmp_path / "r.mcap") as fixed:
            assert 0 < sum(fixed.counts.values())
        return
    assert code == 2
    line = one_line()
    assert str(path) in line
    assert not (tmp_path / "r.mcap").exists()
    assert not list(tmp_path.glob("*.part"))


def test_recovered_bag_is_written_whole_or_not_at_all(tmp_path, good_bag, monkeypatch):
    # A failure half-way (here: the 50th message) leaves neither the output nor a .part.
    calls = {"n": 0}
    real = BagWriter.write

    def failing(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 50:
            raise BagError("injected: No space left on device")
        return real(self, *a, **kw)

    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good_bag.read_bytes()[:good_bag.stat().st_size // 2])
    monkeypatch.setattr(BagWriter, "write", failing)
    with pytest.raises(BagError, match="injected"):
        recover.recover(cut, tmp_path / "fixed.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.mcap"]


def test_a_fresh_bag_carries_and_passes_every_crc(good_bag):
    # The writer enables the data section CRC (mcap's default leaves it 0 = unchecked).
    scan = recover.scan(good_bag)
    assert scan.intact and scan.chunks >= 4 and not scan.faults
    data = good_bag.read_bytes()
    with open(good_bag, "rb") as f:
        from mcap.records import DataEnd
        from mcap.stream_reader import StreamReader
        end = next(r for r in StreamReader(f, emit_chunks=True).records
                   if isinstance(r, DataEnd))
    assert end.data_section_crc != 0
    assert analysis.analyze([good_bag])[1]["1rpr"]["samples"] == 101
    assert zlib.crc32(data) == zlib.crc32(good_bag.read_bytes())  # reading changed nothing
