"""`bag check`: what a (possibly truncated) MCAP file holds, and its recovery to a new,
complete file. Reads record by record, so every chunk finished before a SIGKILL counts."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..errors import BagError
from .reader import READ_ERRORS
from .writer import ROSBAG2_RECORD, BagWriter


@dataclass
class Scan:
    path: Path
    size: int
    complete: bool = False          # footer read: summary and indexes present
    error: str = ""                 # why reading stopped before the footer
    profile: str = ""
    library: str = ""
    schemas: dict = field(default_factory=dict)    # id -> Schema
    channels: dict = field(default_factory=dict)   # id -> Channel
    counts: dict = field(default_factory=dict)     # topic -> messages
    metadata: dict = field(default_factory=dict)   # name -> dict
    first_ns: int | None = None
    last_ns: int | None = None

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    def as_dict(self) -> dict:
        span = (self.last_ns - self.first_ns) * 1e-9 if self.messages else 0.0
        return {"path": str(self.path), "bytes": self.size, "complete": self.complete,
                "error": self.error, "profile": self.profile, "library": self.library,
                "messages": self.messages, "duration_s": span,
                "topics": {ch.topic: {"type": self.schemas[ch.schema_id].name
                                      if ch.schema_id in self.schemas else "",
                                      "messages": self.counts.get(ch.topic, 0)}
                           for ch in self.channels.values()},
                "metadata": sorted(self.metadata)}


def _records(path: Path, scan: Scan):
    """Records in file order; stops quietly at a truncated tail (noted in scan.error)."""
    with open(path, "rb") as f:
        try:
            yield from StreamReader(f).records
        except READ_ERRORS as exc:
            scan.error = f"{exc.__class__.__name__}: {exc}" if str(exc) else exc.__class__.__name__


def scan(path, on_message=None) -> Scan:
    """Read every complete record of a file; on_message(scan, channel, message) per message."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise BagError(f"cannot open {path}: {exc.strerror}") from None
    out = Scan(path, size)
    if size == 0:
        out.error = "empty file (0 bytes): the recorder wrote nothing before it stopped"
        return out
    for rec in _records(path, out):
        if isinstance(rec, Header):
            out.profile, out.library = rec.profile, rec.library
        elif isinstance(rec, Schema):
            out.schemas.setdefault(rec.id, rec)
        elif isinstance(rec, Channel):
            out.channels.setdefault(rec.id, rec)
        elif isinstance(rec, Metadata):
            out.metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Message):
            ch = out.channels.get(rec.channel_id)
            if ch is None:
                continue
            out.counts[ch.topic] = out.counts.get(ch.topic, 0) + 1
            out.first_ns = rec.log_time if out.first_ns is None else min(out.first_ns, rec.log_time)
            out.last_ns = rec.log_time if out.last_ns is None else max(out.last_ns, rec.log_time)
            if on_message:
                on_message(out, ch, rec)
        elif isinstance(rec, Footer):
            out.complete = True
    return out


def recover(path, output, overwrite: bool = False) -> Scan:
    """Copy every readable schema, channel, metadata record and message of `path` into a new
    complete bag `output` (a fresh rosbag2 record is written); returns the scan of `path`."""
    path, output = Path(path), Path(output)
    if path.resolve() == output.resolve():
        raise BagError(f"recovery must write a new file, not {path} itself")
    writer: BagWriter | None = None
    topics: dict[int, object] = {}

    def copy(scan_: Scan, ch, msg):
        nonlocal writer
        if writer is None:
            writer = BagWriter(output, overwrite=overwrite)
            for name, data in scan_.metadata.items():
                if name != ROSBAG2_RECORD:
                    writer.add_metadata(name, data)
        if ch.id not in topics:
            sch = scan_.schemas.get(ch.schema_id)
            if sch is None:
                raise BagError(f"{path}: channel {ch.topic} has no schema record")
            topics[ch.id] = writer.add_topic(
                ch.topic, sch.name, ch.metadata.get("offered_qos_profiles", ""),
                definition=sch.data.decode(), type_hash=ch.metadata.get("topic_type_hash", ""))
        writer.write(topics[ch.id], bytes(msg.data), msg.log_time, msg.publish_time,
                     msg.sequence)

    try:
        result = scan(path, copy)
    finally:
        if writer is not None:
            writer.finish()
    if writer is None:
        raise BagError(f"{path}: no complete message to recover ({result.error or 'no messages'})")
    return result
