"""Read a complete, verified ROS 2 MCAP bag (no rclpy): topics, counts, metadata, raw and
decoded messages.

The whole file is verified first (bag/verify.py: every chunk CRC, the data section and
summary CRCs) and must be a ROS 2 bag (profile ros2, cdr messages, ros2msg schemas). A file
without its summary (a killed recorder) or with a damaged chunk is refused with a pointer to
`rpr-flex bag check`, which reports what it holds and recovers the verified part.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Chunk, Message, Schema
from mcap_ros2.decoder import DecoderFactory

from .. import inputs
from ..errors import BagError, quote
from . import chunks, schema
from .verify import CHUNK_ERRORS, Scan, reason, scan
from .writer import CONTROL_RECORD, PACKAGE_RECORD

READ_ERRORS = CHUNK_ERRORS + (IndexError, KeyError, NotImplementedError)  # + CDR decoding


@dataclass(frozen=True)
class Raw:
    """One recorded message: topic, type name, receive and stamp times, CDR bytes."""
    topic: str
    type: str
    log_time: int      # ns, receive time
    publish_time: int  # ns, message stamp
    data: bytes        # CDR, with its encapsulation header


class Bag:
    """A finished bag opened for reading (use as a context manager).

    Its messages are read chunk by chunk through bag/chunks.py (bounded decompression), and
    only from topics whose schema passed schema.check: a message type of the topic
    contract's packages (or of `packages`, an explicit allow-list), with the installed
    type's definition, one type per topic."""

    def __init__(self, path, packages=()):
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
        self.packages = schema.contract_packages() | frozenset(packages)
        self._checked: set[int] = set()   # channel ids whose schema passed
        self._file = inputs.open_regular(self.path, "bag", BagError)
        try:
            self._reader = SeekingReader(self._file, validate_crcs=True,
                                         record_size_limit=check.size)
            self.summary = self._reader.get_summary()
        except READ_ERRORS as exc:
            self.close()
            raise BagError(f"{self.path}: unreadable summary ({reason(exc)})") from None
        try:
            self._check_summary(check)
            self._package = self._read_package()
        except BagError:
            self.close()
            raise

    def _check_summary(self, check: Scan) -> None:
        """The summary must index the chunks the verified pass read, each once, and name a
        schema for every channel: the messages are found through it."""
        if self.summary is None:
            raise BagError(f"{self.path}: no summary section; run `rpr-flex bag check "
                           f"{self.path}` to recover it")
        indexed = sorted(c.chunk_start_offset for c in self.summary.chunk_indexes)
        if indexed and indexed != sorted(check.chunk_offsets):
            raise BagError(f"{self.path}: its summary indexes {len(indexed)} chunks, not the "
                           f"{check.chunks} it holds; run `rpr-flex bag check {self.path}` "
                           f"and use the recovered file")
        for ch in self.summary.channels.values():
            if ch.schema_id not in self.summary.schemas:
                raise BagError(f"{self.path}: topic {quote(ch.topic)} has no schema record")

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def topics(self) -> dict[str, str]:
        """topic -> type name; BagError for a topic recorded under two types."""
        s, out = self.summary, {}
        for ch in s.channels.values():
            name = s.schemas[ch.schema_id].name
            if out.setdefault(ch.topic, name) != name:
                raise BagError(f"{self.path}: topic {quote(ch.topic)} is recorded with two "
                               f"types, {quote(out[ch.topic])} and {quote(name)}")
        return out

    @property
    def counts(self) -> dict[str, int]:
        """Messages per topic, from the summary's statistics."""
        s = self.summary
        stats = s.statistics.channel_message_counts if s.statistics else {}
        out: dict[str, int] = {}
        for cid, ch in s.channels.items():
            out[ch.topic] = out.get(ch.topic, 0) + stats.get(cid, 0)
        return out

    def metadata(self) -> dict[str, dict[str, str]]:
        """Every metadata record, name -> {key: value}."""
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

    def _channels(self, topics) -> dict[int, object]:
        """id -> channel of the chosen topics (all: None), each schema checked once."""
        types = self.topics
        chosen = {cid: ch for cid, ch in self.summary.channels.items()
                  if topics is None or ch.topic in topics}
        for cid, ch in chosen.items():
            if cid not in self._checked:
                sch = self.summary.schemas[ch.schema_id]
                try:
                    schema.check(types[ch.topic], sch.data, self.packages)
                except BagError as exc:
                    raise BagError(f"{self.path}: topic {ch.topic}: {exc}") from None
                self._checked.add(cid)
        return chosen

    def _messages(self, topics) -> Iterator[tuple[object, Message]]:
        """(channel, message) of the chosen topics in log-time order (ties: file order),
        chunk by chunk through the summary's chunk index (mcap's SeekingReader order)."""
        chosen = self._channels(topics)
        if not self.summary.chunk_indexes:  # a bag without chunks: its verified pass
            found = []
            scan(self.path, lambda _, ch, msg: ch.id in chosen and found.append((ch, msg)))
            yield from sorted(found, key=lambda item: item[1].log_time)
            return
        heap = [(c.message_start_time, c.chunk_start_offset, -1, c)
                for c in self.summary.chunk_indexes
                if not c.message_index_offsets or chosen.keys() & c.message_index_offsets]
        heapq.heapify(heap)
        while heap:
            _, offset, index, item = heapq.heappop(heap)
            if index >= 0:
                yield chosen[item.channel_id], item
                continue
            self._file.seek(item.chunk_start_offset + 1 + 8)  # past opcode and length
            for i, rec in enumerate(chunks.records(Chunk.read(ReadDataStream(self._file)))):
                if isinstance(rec, Message) and rec.channel_id in chosen:
                    heapq.heappush(heap, (rec.log_time, offset, i, rec))

    def _raw(self, ch, msg: Message) -> Raw:
        return Raw(ch.topic, self.summary.schemas[ch.schema_id].name, msg.log_time,
                   msg.publish_time, bytes(msg.data))

    def raw(self, topics: list[str] | None = None) -> Iterator[Raw]:
        """Messages in log-time order."""
        try:
            for ch, msg in self._messages(topics):
                yield self._raw(ch, msg)
        except READ_ERRORS as exc:
            raise BagError(f"{self.path}: unreadable record ({reason(exc)})") from None

    def decoded(self, topics: list[str] | None = None) -> Iterator[tuple[Raw, object]]:
        """(raw, decoded message) in log-time order, decoded by the installed definition of
        its type (the bag's own lays its fields out the same: schema.check), so no text of
        the bag reaches a parser."""
        try:
            for ch, msg in self._messages(topics):
                raw = self._raw(ch, msg)
                yield raw, _decoder(raw.type)(msg.data)
        except READ_ERRORS as exc:
            raise BagError(f"{self.path}: cannot decode a message ({reason(exc)})") from None


@lru_cache(maxsize=None)
def _decoder(type_name: str):
    """CDR bytes -> message of an installed type (mcap_ros2's dynamic decoder)."""
    installed = Schema(id=1, name=type_name, encoding="ros2msg",
                       data=schema.definition(type_name).encode())
    return DecoderFactory().decoder_for("cdr", installed)
