"""Issue 17, class 3: a bag never explodes. Every chunk any reader decompresses (bag check,
its recovery, analyze, replay) is bounded by its declared size and by a ratio to its
compressed size (bag/chunks.py), so a chunk that lies is refused with one line, in bounded
time and memory, whatever its compression. Each hostile bag is read by a process of its own
under the issue's 3 GB address-space limit (cli_child)."""
import pytest
from cli_child import assert_refused, rpr_flex

import hostile_bags
from rpr_flex_ros.bag import chunks

TIMEOUT = 60  # s; the zstd bomb took 499 s to read through


def _readers(path, tmp_path):
    """Every command that reads a bag, each given `path`."""
    return {"bag check": ("bag", "check", path, "-o", tmp_path / "r.mcap"),
            "analyze": ("analyze", path),
            "replay": ("replay", path)}


BOMBS = {
    # (compression, bytes it inflates to, bytes it declares (None: the truth), frame has
    #  its content size, words of the refusal)
    # the issue's: 65 kB whose one zstd chunk inflates to 2**31 - 2 bytes, declared
    "zstd 2**31 - 2 from 65 kB": ("zstd", 2 ** 31 - 2, None, True, "ratio"),
    # the issue's: 14 MB of lz4 inflating to 3.64 GB, declaring 1000 bytes
    "lz4 3.64 GB declaring 1000": ("lz4", 3_640_000_000, 1000, True, "declares 1000 bytes"),
    # inside the ratio (lz4 reaches 255x at most), declared: 119 million empty records,
    # which mcap skips one by one; refused at the first
    "lz4 1 GiB of zeros, declared": ("lz4", 1 << 30, None, True, "opcode 0x00"),
    "zstd 64 MiB declaring 1000, frame with its size": (
        "zstd", 64 << 20, 1000, True, "zstd frame"),
    "zstd 64 MiB declaring 1000, frame without its size": (
        "zstd", 64 << 20, 1000, False, "its declared 1000 bytes"),
    "zstd 1000 bytes declaring 64 MiB": ("zstd", 1000, 64 << 20, True, "ratio"),
    "lz4 1000 bytes declaring 500": ("lz4", 1000, 500, True, "declares 500 bytes"),
    "lz4 500 bytes declaring 1000": ("lz4", 500, 1000, True, "inflates to 500"),
    "over 2**31 declared": ("zstd", 1000, 2 ** 40, True, "over the 2147483648 byte limit"),
}


@pytest.fixture(scope="module", params=BOMBS)
def bomb(request, tmp_path_factory):
    kind, size, declares, framed, words = BOMBS[request.param]
    path = tmp_path_factory.mktemp("bombs") / "bomb.mcap"
    hostile_bags.bomb(path, kind, size, declares, content_size=framed)
    return path, words


@pytest.mark.parametrize("reader", ["bag check", "analyze", "replay"])
def test_a_chunk_that_lies_about_its_size_is_refused_by_every_reader(bomb, reader, tmp_path):
    path, words = bomb
    p = rpr_flex(*_readers(path, tmp_path)[reader], timeout=TIMEOUT)
    assert_refused(p, str(path), words)
    assert not (tmp_path / "r.mcap").exists()


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_the_most_compressible_stream_a_recorder_makes_is_read(tmp_path, compression):
    # one constant pose every ms (only the stamps and times move): ~70x with zstd, the
    # highest ratio of a recorded stream, well inside MAX_RATIO
    path = tmp_path / "constant.mcap"
    same = hostile_bags.pose(0)
    hostile_bags.write(path, [("/rpr/platform_pose", "geometry_msgs/msg/PoseStamped", None)],
                       [(0, k * 10 ** 6, same) for k in range(20000)],
                       compression=getattr(hostile_bags.CompressionType, compression.upper()))
    p = rpr_flex("bag", "check", path, "--no-recover")
    assert p.returncode == 0 and "CRCs verified" in p.stdout, p.stderr


def test_the_ratio_bound_is_exact(good_bag, monkeypatch):
    # a chunk at exactly MAX_RATIO is inflated, one byte more is not: the bound is the
    # declared size against MAX_RATIO times the compressed size, nothing looser
    from mcap.data_stream import ReadDataStream
    from mcap.reader import make_reader
    from mcap.records import Chunk
    with open(good_bag, "rb") as f:
        index = make_reader(f).get_summary().chunk_indexes[0]
        f.seek(index.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(f))
    monkeypatch.setattr(chunks, "MAX_RATIO", chunk.uncompressed_size / len(chunk.data))
    assert chunks.records(chunk)
    monkeypatch.setattr(chunks, "MAX_RATIO", (chunk.uncompressed_size - 1) / len(chunk.data))
    with pytest.raises(chunks.ChunkError, match="ratio"):
        chunks.records(chunk)


def test_unknown_and_uncompressed_chunks_that_lie_are_refused(tmp_path):
    # mcap reads an unknown compression as none; an uncompressed chunk must hold its size
    for fields, words in (({"compression": "gzip"}, "unknown compression 'gzip'"),
                          ({"compression": "", "uncompressed_size": 10 ** 6},
                           "is uncompressed but declares 1000000 bytes")):
        path = tmp_path / "x.mcap"
        with hostile_bags.lying_chunks(**fields):
            hostile_bags.write(path, [("/rpr/platform_pose", "geometry_msgs/msg/PoseStamped",
                                       None)], [(0, 1, hostile_bags.pose(1))],
                               compression=hostile_bags.CompressionType.NONE)
        assert_refused(rpr_flex("bag", "check", path, "-o", tmp_path / "r.mcap"), words)
        assert_refused(rpr_flex("analyze", path), words)


def test_a_bomb_beside_good_chunks_costs_only_itself(tmp_path, good_bag):
    # a good bag's first chunk made to declare a size over the ratio (the field after its
    # two time stamps): bag check names it and recovers the other chunks, analyze refuses
    from mcap.reader import make_reader
    data = bytearray(good_bag.read_bytes())
    path = tmp_path / "mixed.mcap"
    with open(good_bag, "rb") as f:
        first = make_reader(f).get_summary().chunk_indexes[0]
    at = first.chunk_start_offset + 1 + 8 + 16
    data[at:at + 8] = (chunks.MAX_RATIO * first.compressed_size + 1).to_bytes(8, "little")
    path.write_bytes(bytes(data))
    p = rpr_flex("bag", "check", path, "-o", tmp_path / "r.mcap")
    assert p.returncode == 0, p.stderr
    assert "DAMAGED" in p.stdout and "ratio" in p.stdout
    assert (tmp_path / "r.mcap").exists()
    assert_refused(rpr_flex("analyze", path), str(path), "ratio")
