"""The one place a chunk of a bag is decompressed, by every reader (bag check and recovery
through bag/verify.py, analyze and replay through bag/reader.py).

A chunk says how large it is uncompressed; that size is bounded before anything is inflated
(at most MAX_CHUNK_BYTES, and at most MAX_RATIO times its compressed size, so the work of
reading a file is bounded by the file's size), and no decompressor is given room for more
than it: a chunk that inflates beyond its declared size is refused after that size, not
inflated whole (mcap's lz4 path ignores the declared size, its zstd path trusts the frame's
own). Then the CRC of the uncompressed data is checked, and the records parsed, each framed
exactly (so the work of a chunk is its messages', not a loop over junk records).
"""
from __future__ import annotations

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import get_chunk_data_stream

MAX_CHUNK_BYTES = 2 ** 31  # uncompressed; the recorder's chunk_size is at most 2**30
# Uncompressed / compressed size of one chunk. The recorder's chunks of a run compress 1-4x
# (zstd), a stream of one constant message ~70x (zstd; lz4 ~30x); zstd reaches ~30000x only
# on runs of one byte, which no stream of stamped messages is, lz4 ~250x at most.
MAX_RATIO = 1000


class ChunkError(McapError):
    """A chunk refused before or while it is inflated (the message says why)."""


def _declared(chunk: Chunk) -> int:
    size, packed = chunk.uncompressed_size, len(chunk.data)
    if size > MAX_CHUNK_BYTES:
        raise ChunkError(f"declares {size} bytes uncompressed, over the {MAX_CHUNK_BYTES} "
                         f"byte limit")
    if chunk.compression == "" and size != packed:
        raise ChunkError(f"is uncompressed but declares {size} bytes and holds {packed}")
    if size > MAX_RATIO * packed:
        raise ChunkError(f"declares {size} bytes uncompressed from {packed} compressed "
                         f"(ratio {size / max(packed, 1):.0f}, over the limit of "
                         f"{MAX_RATIO})")
    return size


def _zstd(data: bytes, size: int) -> bytes:
    framed = zstandard.frame_content_size(data)  # -1: not in the frame header
    if framed not in (-1, size):
        raise ChunkError(f"declares {size} bytes uncompressed but its zstd frame {framed}")
    inflater = zstandard.ZstdDecompressor()
    if framed == size:
        return inflater.decompress(data, allow_extra_data=False)
    try:  # room for `size` bytes only: more fails ("did not decompress full frame")
        return inflater.decompress(data, max_output_size=size, allow_extra_data=False)
    except zstandard.ZstdError as exc:
        raise ChunkError(f"does not inflate to its declared {size} bytes ({exc})") from None


def _lz4(data: bytes, size: int) -> bytes:
    inflater = lz4.frame.LZ4FrameDecompressor()
    out = inflater.decompress(data, max_length=size + 1)
    if len(out) > size:
        raise ChunkError(f"declares {size} bytes uncompressed but inflates to more")
    if not inflater.eof or inflater.unused_data:
        raise ChunkError("holds an incomplete lz4 frame or data after it")
    return out


_INFLATE = {"zstd": _zstd, "lz4": _lz4, "": lambda data, size: data}


def inflate(chunk: Chunk) -> Chunk:
    """The chunk with its data uncompressed (compression ''), CRC not yet checked;
    ChunkError (or the decompressor's error) if it is refused."""
    size = _declared(chunk)
    if chunk.compression not in _INFLATE:
        raise ChunkError(f"has unknown compression {chunk.compression[:40]!r}")
    data = _INFLATE[chunk.compression](chunk.data, size)
    if len(data) != size:
        raise ChunkError(f"declares {size} bytes uncompressed but inflates to {len(data)}")
    return Chunk(compression="", data=data, message_end_time=chunk.message_end_time,
                 message_start_time=chunk.message_start_time,
                 uncompressed_crc=chunk.uncompressed_crc, uncompressed_size=size)


_MESSAGE_HEADER = 22  # bytes of a Message record before its data


def _read(opcode: int, stream: ReadDataStream, length: int):
    if opcode == Opcode.MESSAGE:
        if length < _MESSAGE_HEADER:
            raise ChunkError(f"holds a message record of {length} bytes, shorter than its "
                             f"{_MESSAGE_HEADER} byte header")
        return Message.read(stream, length)
    if opcode == Opcode.SCHEMA:
        return Schema.read(stream)
    if opcode == Opcode.CHANNEL:
        return Channel.read(stream)
    raise ChunkError(f"holds a record of opcode 0x{opcode:02x}, not a schema, channel or "
                     f"message (all a chunk may hold)")


def records(chunk: Chunk, parse: bool = True) -> list:
    """The chunk's records (parse=False: none, only the checks) after its size, its
    decompression and the CRC of its uncompressed data were checked. Each record must be
    a schema, channel or message whose fields fill exactly its stated length (mcap would
    skip any other record, so a chunk of empty records costs a loop per 9 bytes, and let a
    message shorter than its header swallow the rest of the chunk)."""
    plain = inflate(chunk)
    stream, size = get_chunk_data_stream(plain, validate_crc=True)
    out = []
    while parse and stream.count < size:
        start = stream.count
        opcode, length = stream.read1(), stream.read8()
        if length > size - stream.count:
            raise ChunkError(f"holds a record at byte {start} of {length} bytes, past its "
                             f"end ({size} bytes)")
        out.append(_read(opcode, stream, length))
        if stream.count != start + 9 + length:
            raise ChunkError(f"holds a record at byte {start} whose fields do not fill its "
                             f"{length} bytes")
    return out
