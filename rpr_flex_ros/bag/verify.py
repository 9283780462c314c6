"""One pass over an MCAP file, record by record, that checks everything its writer sealed:
the magic, the record framing, every chunk's size and CRC (bag/chunks.py, which bounds its
decompression), the data section CRC (mcap's StreamReader with
validate_crcs; a DataEnd record must be there, as a reader skips a record whose opcode it
does not know) and the summary CRC (Footer.summary_crc: the mcap library writes it but does
not check it, so it is checked here). A damaged chunk is named by its byte offset and log-time
range and its messages are not counted; reading stops quietly at a truncated tail (a killed
recorder). Every read of a bag goes through this pass: analyze and replay (bag.reader.Bag),
bag check and its recovery (bag.recover), which copies only verified chunks.
"""
from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import InvalidMagic, McapError
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, DataEnd, Footer, Header, Message, Metadata,
                          Schema)
from mcap.stream_reader import CRCValidationError, StreamReader
from zstandard import ZstdError

from .. import inputs
from ..errors import BagError, quote
from . import chunks

# What a damaged record or chunk raises inside the mcap library and its decompressors
# (lz4.frame raises RuntimeError; CRCValidationError and UnicodeDecodeError are ValueErrors;
# a damaged length field asks for more memory than there is).
READ_ERRORS = (McapError, ZstdError, struct.error, EOFError, ValueError, OSError,
               OverflowError, MemoryError)
CHUNK_ERRORS = READ_ERRORS + (RuntimeError,)
MAGIC_BYTES = 8


@dataclass(frozen=True)
class Fault:
    """A chunk that failed verification; its messages are left out."""
    offset: int       # byte offset of the chunk record
    start_ns: int     # log time of its first and last message (as its header says)
    end_ns: int
    problem: str

    def describe(self, origin_ns: int | None) -> str:
        """One line: where the chunk is, which log times it held (from origin_ns), why refused."""
        t0 = origin_ns if origin_ns is not None else self.start_ns
        return (f"chunk at byte {self.offset} (messages logged {(self.start_ns - t0) * 1e-9:.3f}"
                f"..{(self.end_ns - t0) * 1e-9:.3f} s into the bag) {self.problem}")

    def as_dict(self) -> dict:
        """The fault as plain data (JSON)."""
        return {"offset": self.offset, "start_ns": self.start_ns, "end_ns": self.end_ns,
                "problem": self.problem}


@dataclass
class Scan:
    """What a scan of an MCAP file found: completeness, counts, times and damage."""
    path: Path
    size: int
    complete: bool = False          # footer read: summary and indexes present
    error: str = ""                 # why reading stopped before the footer
    mcap: bool = True               # the file starts with the MCAP magic
    header: bool = False            # its Header record was read (profile, library)
    faults: list = field(default_factory=list)     # Fault per damaged chunk
    data_crc: str = ""              # data section CRC mismatch, if any
    data_end: bool = False          # its DataEnd record (which holds that CRC) was read
    summary_crc: str = ""           # summary CRC mismatch, if any
    profile: str = ""
    library: str = ""
    schemas: dict = field(default_factory=dict)    # id -> Schema
    channels: dict = field(default_factory=dict)   # id -> Channel
    counts: dict = field(default_factory=dict)     # topic -> messages
    metadata: dict = field(default_factory=dict)   # name -> dict
    first_ns: int | None = None
    last_ns: int | None = None
    chunks: int = 0                 # chunks read, verified or not
    chunk_offsets: list = field(default_factory=list)  # byte offset of each chunk record
    origin_ns: int | None = None    # earliest chunk start seen (for naming time ranges)

    @property
    def messages(self) -> int:
        """Messages read, all topics."""
        return sum(self.counts.values())

    @property
    def damage(self) -> str:
        """One line on what is damaged ('' if every CRC matched)."""
        if self.faults:
            more = f" (and {len(self.faults) - 1} more damaged chunks)" if len(self.faults) > 1 \
                else ""
            return self.faults[0].describe(self.origin_ns) + more
        return self.data_crc or self.summary_crc

    @property
    def foreign(self) -> str:
        """Why this MCAP is not a ROS 2 bag ('' if it is one: profile ros2, every channel
        cdr with a ros2msg schema)."""
        if not self.header or self.profile != "ros2":
            return (f"MCAP profile {quote(self.profile)} (written by {quote(self.library)}), "
                    f"not a ROS 2 bag (profile 'ros2')")
        for ch in self.channels.values():
            sch = self.schemas.get(ch.schema_id)
            if ch.message_encoding != "cdr" or sch is None or sch.encoding != "ros2msg":
                return (f"topic {quote(ch.topic)} is not cdr with a ros2msg schema (message "
                        f"encoding {quote(ch.message_encoding)}): not a ROS 2 bag")
        return ""

    @property
    def types(self) -> dict[str, list[str]]:
        """topic -> the type name of each of its channels (one, unless a foreign writer put
        two types on one topic)."""
        out: dict[str, list[str]] = {}
        for ch in self.channels.values():
            sch = self.schemas.get(ch.schema_id)
            names = out.setdefault(ch.topic, [])
            if (sch.name if sch else "") not in names:
                names.append(sch.name if sch else "")
        return out

    @property
    def intact(self) -> bool:
        """Complete, and every chunk, the data section and the summary verified."""
        return self.complete and not self.error and not self.damage

    def as_dict(self) -> dict:
        """The scan as plain data (JSON, `rpr-flex bag check --format json`)."""
        span = (self.last_ns - self.first_ns) * 1e-9 if self.messages else 0.0
        return {"path": str(self.path), "bytes": self.size, "complete": self.complete,
                "intact": self.intact, "error": self.error, "profile": self.profile,
                "library": self.library, "messages": self.messages, "duration_s": span,
                "chunks": self.chunks, "damaged_chunks": [f.as_dict() for f in self.faults],
                "damage": self.damage,
                "topics": {topic: {"type": ", ".join(types),
                                   "messages": self.counts.get(topic, 0)}
                           for topic, types in self.types.items()},
                "metadata": sorted(self.metadata)}


class _Callback(Exception):
    """An error of the on_message callback, carried past the read-error handlers."""


def reason(exc: BaseException) -> str:
    """'Kind: message' of an exception, the message quoted within bounds."""
    text = str(exc)
    return f"{exc.__class__.__name__}: {quote(text)[1:-1]}" if text else exc.__class__.__name__


def _problem(exc: BaseException) -> str:
    if isinstance(exc, chunks.ChunkError):
        return f"is refused: it {exc}"
    if isinstance(exc, CRCValidationError):
        return (f"fails its CRC check (stored 0x{exc.expected:08x}, computed "
                f"0x{exc.actual:08x})")
    return f"is unreadable ({reason(exc)})"


def _summary_crc(f, footer: Footer, footer_offset: int) -> str:
    """'' if the summary section and footer prefix match Footer.summary_crc (or it is 0)."""
    if footer.summary_crc == 0 or footer.summary_start == 0:
        return ""
    if not MAGIC_BYTES <= footer.summary_start <= footer_offset:
        return f"footer points to a summary at byte {footer.summary_start}, outside the file"
    f.seek(footer.summary_start)
    crc = zlib.crc32(f.read(footer_offset - footer.summary_start))
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, footer.summary_start,
                                 footer.summary_offset_start), crc)
    if crc != footer.summary_crc:
        return (f"summary section fails its CRC check (stored 0x{footer.summary_crc:08x}, "
                f"computed 0x{crc:08x})")
    return ""


def scan(path, on_message=None, messages: bool = True) -> Scan:
    """Read and verify every record of a file; on_message(scan, channel, message) per message
    of a verified chunk. BagError only if the path cannot be opened as a regular file. With
    messages=False the chunks are only checked, not parsed (no counts; schemas and
    channels from outside the chunks, i.e. the summary): what Bag needs, 4x faster.

    A damaged chunk may have held the schema and channel records that later messages need
    (they are repeated in the summary): then, and before a callback sees any message, a
    first pass collects them."""
    first = _pass(Path(path), None, None, messages)
    if not (first.faults or on_message) or not first.mcap or not messages:
        return first
    return _pass(Path(path), on_message, first, messages)


def _pass(path: Path, on_message, known: Scan | None, messages: bool) -> Scan:
    with inputs.open_regular(path, "bag", BagError) as f:
        size = os.fstat(f.fileno()).st_size
        out = Scan(path, size)
        if known is not None:
            out.schemas.update(known.schemas)
            out.channels.update(known.channels)
        if size == 0:
            out.mcap = False
            out.error = "empty file (0 bytes): the recorder wrote nothing before it stopped"
            return out
        if size < 2 * MAGIC_BYTES:
            out.mcap = False
            out.error = f"not an MCAP file ({size} bytes, shorter than its two magic numbers)"
            return out
        _read(f, out, on_message, messages)
    return out


def _read(f, out: Scan, on_message, messages: bool) -> None:
    start = MAGIC_BYTES
    records = StreamReader(f, emit_chunks=True, validate_crcs=True,
                           record_size_limit=out.size).records
    footer = None
    while True:
        try:
            for rec in records:  # after the Footer, mcap reads and checks the closing magic
                end = f.tell()
                if isinstance(rec, Chunk):
                    _chunk(rec, start, out, on_message, messages)
                elif isinstance(rec, Footer):
                    footer = (rec, start)
                else:
                    _record(rec, out, on_message)
                start = end
            if footer is not None:
                out.complete = True
                out.summary_crc = _summary_crc(f, *footer)
                if not out.data_end and not out.data_crc:  # a reader skips unknown opcodes
                    out.data_crc = ("no DataEnd record before the summary (a damaged "
                                    "opcode?): the data section's CRC cannot be checked")
            return
        except CRCValidationError as exc:  # DataEnd's data section CRC; the summary follows
            out.data_crc = (f"data section fails its CRC check (stored 0x{exc.expected:08x}, "
                            f"computed 0x{exc.actual:08x}): a record outside the chunks' "
                            f"contents is damaged")
            start = f.tell()
            records = StreamReader(f, skip_magic=True, emit_chunks=True,
                                   record_size_limit=out.size).records
        except InvalidMagic:
            out.mcap = footer is not None  # a bad closing magic: the file is still MCAP
            out.error = ("no MCAP magic after the footer" if out.mcap
                         else "not an MCAP file (no MCAP magic at its start)")
            return
        except _Callback as exc:
            raise exc.__cause__ from None
        except READ_ERRORS as exc:
            at = f.tell()
            out.error = ("no MCAP magic after the footer" if footer is not None else
                         f"truncated at byte {at} of a record that starts at byte {start}"
                         if at >= out.size else
                         f"unreadable record at byte {start} ({reason(exc)})")
            return


def _chunk(chunk: Chunk, offset: int, out: Scan, on_message, messages: bool) -> None:
    out.chunks += 1
    out.chunk_offsets.append(offset)
    out.origin_ns = chunk.message_start_time if out.origin_ns is None \
        else min(out.origin_ns, chunk.message_start_time)
    try:
        inner = chunks.records(chunk, parse=messages)
    except CHUNK_ERRORS as exc:
        out.faults.append(Fault(offset, chunk.message_start_time, chunk.message_end_time,
                                _problem(exc)))
        return
    for rec in inner:
        _record(rec, out, on_message)


def _record(rec, out: Scan, on_message) -> None:
    if isinstance(rec, Header):
        out.header, out.profile, out.library = True, rec.profile, rec.library
    elif isinstance(rec, Schema):
        out.schemas.setdefault(rec.id, rec)
    elif isinstance(rec, Channel):
        out.channels.setdefault(rec.id, rec)
    elif isinstance(rec, Metadata):
        out.metadata[rec.name] = dict(rec.metadata)
    elif isinstance(rec, DataEnd):
        out.data_end = True
    elif isinstance(rec, Message):
        ch = out.channels.get(rec.channel_id)
        if ch is None:
            return
        out.counts[ch.topic] = out.counts.get(ch.topic, 0) + 1
        out.first_ns = rec.log_time if out.first_ns is None else min(out.first_ns, rec.log_time)
        out.last_ns = rec.log_time if out.last_ns is None else max(out.last_ns, rec.log_time)
        if on_message:
            try:
                on_message(out, ch, rec)
            except Exception as exc:
                raise _Callback() from exc
