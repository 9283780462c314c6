"""Bags a hostile or foreign writer could make, written with mcap's own Writer (profile ros2,
CRCs on) so that nothing of this package's writer is trusted or needed: any schema name and
definition, several channels on one topic, and chunks that lie about their size."""
from __future__ import annotations

import zlib
from contextlib import contextmanager

import lz4.frame
import mcap.writer
import zstandard
from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message

from rpr_flex_ros.bag import schema
from rpr_flex_ros.bag.writer import PACKAGE_RECORD, package_metadata
from rpr_flex_ros.nodes import messages

NS = 1_000_000_000
ZEROS = bytes(1 << 20)


def pose(t_ns: int, x: float = 0.0, y: float = 0.0, topic=None) -> bytes:
    from rpr_flex_ros import topics
    return serialize_message(messages.set_pose(messages.new(topic or topics.PLATFORM_POSE),
                                               t_ns, x, y, 0.0))


def write(path, channels, records, metadata=None, compression=CompressionType.ZSTD,
          chunk_size=1 << 20, **options) -> None:
    """channels: [(topic, schema name, definition (text or bytes) or None: the installed one)],
    registered in
    that order (channel k has id k + 1); records: [(channel index, log time ns, cdr bytes)],
    publish time = log time; metadata: {record name: {key: value}} (default: a package
    record of 1rpr without parameters); options: mcap Writer's (index_types, use_chunking)."""
    with open(path, "wb") as f:
        w = Writer(f, compression=compression, chunk_size=chunk_size, enable_crcs=True,
                   enable_data_crcs=True, **options)
        w.start(profile="ros2", library="a stranger")
        for name, data in (metadata or {PACKAGE_RECORD: package_metadata("1rpr")}).items():
            w.add_metadata(name, data)
        schemas, ids = {}, []
        for topic, type_name, definition in channels:
            text = schema.definition(type_name) if definition is None else definition
            text = text if isinstance(text, bytes) else text.encode()
            if (type_name, text) not in schemas:
                schemas[type_name, text] = w.register_schema(type_name, "ros2msg", text)
            ids.append(w.register_channel(topic, "cdr", schemas[type_name, text],
                                          {"offered_qos_profiles": "", "topic_type_hash": ""}))
        for k, (index, log_time, data) in enumerate(records):
            w.add_message(ids[index], log_time=log_time, data=data, publish_time=log_time,
                          sequence=k)
        w.finish()


@contextmanager
def lying_chunks(**fields):
    """Every chunk mcap's Writer makes meanwhile gets these fields instead of its own (data,
    compression, uncompressed_size, uncompressed_crc)."""
    real = mcap.writer.Chunk
    mcap.writer.Chunk = lambda **kw: real(**{**kw, **fields})
    try:
        yield
    finally:
        mcap.writer.Chunk = real


def zeros_frame(kind: str, size: int, content_size: bool = True) -> tuple[bytes, int]:
    """(a zstd or lz4 frame of `size` zero bytes, their CRC), compressed piece by piece."""
    crc, left, out = 0, size, []
    if kind == "zstd":
        z = zstandard.ZstdCompressor(level=1, write_content_size=content_size)
        packer = z.compressobj(size=size if content_size else -1)
    else:
        packer = lz4.frame.LZ4FrameCompressor()
        out.append(packer.begin())
    while left:
        piece = ZEROS[:min(left, len(ZEROS))]
        out.append(packer.compress(piece))
        crc = zlib.crc32(piece, crc)
        left -= len(piece)
    out.append(packer.flush())
    return b"".join(out), crc


def bomb(path, kind: str, inflates_to: int, declares: int | None = None,
         content_size: bool = True) -> None:
    """A bag of one platform and one reference pose whose one chunk is `kind` (zstd, lz4)
    data that inflates to `inflates_to` zero bytes and declares `declares` (default: the
    truth) with a CRC that matches those zeros: only a bound on the size stops reading it."""
    from rpr_flex_ros import topics
    data, crc = zeros_frame(kind, inflates_to, content_size)
    declared = inflates_to if declares is None else declares
    if declares is not None and declares != inflates_to:
        crc = zlib.crc32(ZEROS[:declares]) if declares <= len(ZEROS) else crc
    with lying_chunks(data=data, compression=kind, uncompressed_size=declared,
                      uncompressed_crc=crc):
        write(path, [(t.name, t.type, None) for t in (topics.PLATFORM_POSE,
                                                       topics.REFERENCE_POSE)],
              [(0, NS, pose(NS)), (1, NS, pose(NS))])


def copy(src, dst, keep=lambda raw: True, metadata=None, extra=()) -> None:
    """dst: the messages of bag src for which keep(raw) holds, its metadata records (those
    named in `metadata` replaced) and `extra` messages [(topic, cdr, log time)] added."""
    from rpr_flex_ros.bag.reader import Bag
    from rpr_flex_ros.bag.writer import ROSBAG2_RECORD, BagWriter
    with Bag(src) as old, BagWriter(dst, overwrite=True) as new:
        for name, record in old.metadata().items():
            if name != ROSBAG2_RECORD:
                new.add_metadata(name, (metadata or {}).get(name, record))
        channels = {t: new.add_topic(t, type_name) for t, type_name in old.topics.items()}
        for raw in old.raw():
            if keep(raw):
                new.write(channels[raw.topic], raw.data, raw.log_time, raw.publish_time)
        for topic, data, log_time in extra:
            new.write(channels[topic], data, log_time)
