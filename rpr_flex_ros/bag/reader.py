"""Read a complete, verified ROS 2 MCAP bag (no rclpy): topics, counts, metadata, raw and
decoded messages.

The whole file is verified first (bag/verify.py: every chunk CRC, the data section and
summary CRCs) and must be a ROS 2 bag (profile ros2, cdr messages, ros2msg schemas). A file
without its summary (a killed recorder) or with a damaged chunk is refused with a pointer to
`rpr-flex bag check`, which reports what it holds and recovers the verified part.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from mcap.reader import SeekingReader
from mcap_ros2.decoder import DecoderFactory

from .. import inputs
from ..errors import BagError, quote
from .verify import CHUNK_ERRORS, reason, scan
from .writer import CONTROL_RECORD, PACKAGE_RECORD

READ_ERRORS = CHUNK_ERRORS + (IndexError, KeyError, NotImplementedError)  # + CDR decoding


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
        check = scan(self.path, messages=False)
        if not check.mcap:
            raise BagError(f"{self.path}: {check.error}")
        if check.damage:
            raise BagError(f"{self.path} is damaged: {check.damage}; run `rpr-flex bag check "
                           f"{self.path}` to recover the verified chunks")
        if not check.complete or check.error:
            raise BagError(f"{self.path} is not a complete MCAP file ("
                           f"{check.error or 'no summary'}: the recorder was killed or the file "
                           f"is truncated); run `rpr-flex bag check {self.path}` to see what it "
                           f"holds and recover it")
        if check.foreign:
            raise BagError(f"{self.path}: {check.foreign}")
        try:
            self._file = open(self.path, "rb")
        except OSError as exc:
            raise BagError(f"cannot open {self.path}: {exc.strerror}") from None
        try:
            self._reader = SeekingReader(self._file, validate_crcs=True,
                                         decoder_factories=[DecoderFactory()],
                                         record_size_limit=check.size)
            self.summary = self._reader.get_summary()
        except READ_ERRORS as exc:
            self.close()
            raise BagError(f"{self.path}: unreadable summary ({reason(exc)})") from None
        if self.summary is None:
            self.close()
            raise BagError(f"{self.path}: no summary section; run `rpr-flex bag check "
                           f"{self.path}` to recover it")
        try:
            self._package = self._read_package()
        except BagError:
            self.close()
            raise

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
        try:
            return {m.name: dict(m.metadata) for m in self._reader.iter_metadata()}
        except READ_ERRORS as exc:
            raise BagError(f"{self.path}: unreadable metadata record ({exc})") from None

    def package(self) -> dict:
        """The rpr_flex_ros record: package_version, manipulator, parameters (dict)."""
        return self._package

    def control(self) -> dict:
        """The rpr_flex_ros_control record of a closed-loop run: sync, law, gains (dict);
        {} for a bag without one (a prescribed run)."""
        rec = self.metadata().get(CONTROL_RECORD)
        if not rec:
            return {}
        where = f"{self.path}: metadata record {CONTROL_RECORD}, gains"
        gains = inputs.parse_json(rec.get("gains", "{}"), where, BagError)
        if not isinstance(gains, dict):
            raise BagError(f"{where}: expected a JSON object, got {quote(gains)}")
        return {"sync": rec.get("sync", ""), "law": rec.get("law", ""), "gains": gains}

    def _read_package(self) -> dict:
        rec = self.metadata().get(PACKAGE_RECORD, {})
        params = rec.get("parameters")
        where = f"{self.path}: metadata record {PACKAGE_RECORD}, parameters"
        parameters = inputs.parse_json(params, where, BagError) if params else {}
        if not isinstance(parameters, dict):
            raise BagError(f"{where}: expected a JSON object, got {quote(parameters)}")
        return {"package_version": rec.get("package_version", ""),
                "manipulator": rec.get("manipulator", ""),
                "parameters": parameters}

    def raw(self, topics: list[str] | None = None) -> Iterator[Raw]:
        """Messages in log-time order."""
        try:
            for sch, ch, msg in self._reader.iter_messages(topics=topics, log_time_order=True):
                yield Raw(ch.topic, sch.name if sch else "", msg.log_time, msg.publish_time,
                          bytes(msg.data))
        except READ_ERRORS as exc:
            raise BagError(f"{self.path}: unreadable record ({reason(exc)})") from None

    def decoded(self, topics: list[str] | None = None) -> Iterator[tuple[Raw, object]]:
        """(raw, decoded message) in log-time order, decoded from the bag's own schemas."""
        try:
            for sch, ch, msg, ros in self._reader.iter_decoded_messages(
                    topics=topics, log_time_order=True):
                yield (Raw(ch.topic, sch.name if sch else "", msg.log_time, msg.publish_time,
                           bytes(msg.data)), ros)
        except READ_ERRORS as exc:
            raise BagError(f"{self.path}: cannot decode a message ({reason(exc)})") from None
