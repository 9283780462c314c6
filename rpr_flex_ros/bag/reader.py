"""Read a complete MCAP bag (no rclpy): topics, counts, metadata, raw and decoded messages.

A file without its summary (a killed recorder) is refused with a pointer to `rpr-flex bag
check`, which reports what it holds and recovers it (bag/recover.py).
"""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap_ros2.decoder import DecoderFactory

from ..errors import BagError
from .writer import PACKAGE_RECORD

READ_ERRORS = (McapError, struct.error, EOFError, ValueError, OSError)


@dataclass(frozen=True)
class Raw:
    topic: str
    type: str
    log_time: int      # ns, receive time
    publish_time: int  # ns, message stamp
    data: bytes        # CDR, with its encapsulation header


class Bag:
    """A finished bag opened for reading (use as a context manager)."""

    def __init__(self, path):
        self.path = Path(path)
        try:
            self._file = open(self.path, "rb")
        except OSError as exc:
            raise BagError(f"cannot open {self.path}: {exc.strerror}") from None
        self._reader = SeekingReader(self._file, decoder_factories=[DecoderFactory()])
        try:
            self.summary = self._reader.get_summary()
        except READ_ERRORS:
            self.summary = None
        if self.summary is None:
            self.close()
            raise BagError(f"{self.path} is not a complete MCAP file (no summary: the recorder "
                           f"was killed or the file is truncated); run `rpr-flex bag check "
                           f"{self.path}` to see what it holds and recover it")

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def topics(self) -> dict[str, str]:
        """topic -> type name."""
        s = self.summary
        return {ch.topic: s.schemas[ch.schema_id].name if ch.schema_id in s.schemas else ""
                for ch in s.channels.values()}

    @property
    def counts(self) -> dict[str, int]:
        s = self.summary
        stats = s.statistics.channel_message_counts if s.statistics else {}
        return {ch.topic: stats.get(cid, 0) for cid, ch in s.channels.items()}

    def metadata(self) -> dict[str, dict[str, str]]:
        return {m.name: dict(m.metadata) for m in self._reader.iter_metadata()}

    def package(self) -> dict:
        """The rpr_flex_ros record: package_version, manipulator, parameters (dict)."""
        rec = self.metadata().get(PACKAGE_RECORD, {})
        params = rec.get("parameters")
        return {"package_version": rec.get("package_version", ""),
                "manipulator": rec.get("manipulator", ""),
                "parameters": json.loads(params) if params else {}}

    def raw(self, topics: list[str] | None = None) -> Iterator[Raw]:
        """Messages in log-time order."""
        try:
            for sch, ch, msg in self._reader.iter_messages(topics=topics, log_time_order=True):
                yield Raw(ch.topic, sch.name if sch else "", msg.log_time, msg.publish_time,
                          bytes(msg.data))
        except READ_ERRORS as exc:
            raise BagError(f"{self.path}: unreadable record ({exc})") from None

    def decoded(self, topics: list[str] | None = None) -> Iterator[tuple[Raw, object]]:
        """(raw, decoded message) in log-time order, decoded from the bag's own schemas."""
        try:
            for sch, ch, msg, ros in self._reader.iter_decoded_messages(
                    topics=topics, log_time_order=True):
                yield (Raw(ch.topic, sch.name if sch else "", msg.log_time, msg.publish_time,
                           bytes(msg.data)), ros)
        except READ_ERRORS as exc:
            raise BagError(f"{self.path}: cannot decode ({exc})") from None
