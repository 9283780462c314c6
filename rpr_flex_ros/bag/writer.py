"""Write one MCAP bag in rosbag2's conventions (profile ros2, ros2msg schemas, cdr messages,
zstd/lz4 chunks, channel metadata offered_qos_profiles + topic_type_hash, and a "rosbag2"
metadata record with serialized_metadata), so `ros2 bag info/play` and Foxglove open it.

Loss on SIGKILL is bounded: the open chunk is finished and flushed at least every
flush_period seconds; finish() writes the summary and indexes.
"""
from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType, IndexType, Writer

from .. import __version__, output
from ..errors import BagError, RprFlexError
from . import schema

ROS_DISTRO = "jazzy"
METADATA_VERSION = 9  # rosbag2 BagMetadata version written by Jazzy (QoS policies as strings)
PACKAGE_RECORD = "rpr_flex_ros"  # metadata record: package version and manipulator parameters
CONTROL_RECORD = "rpr_flex_ros_control"  # effort mode: sync, control law and its gains
ROSBAG2_RECORD = "rosbag2"
MIN_FREE_BYTES = 16 * 2 ** 20
COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
               "none": CompressionType.NONE}
INFINITE_NS = 9_223_372_036_854_775_807  # RMW_DURATION_INFINITE
# No attachments are written, so no (empty) attachment index group: an empty group's summary
# offset is flagged as an error by MCAP validators (`mcap doctor`).
INDEXES = IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA


def _rmw_time(ns: int) -> dict:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def qos_yaml(profiles: list[dict]) -> str:
    """offered_qos_profiles text (rosbag2 metadata version 9) from plain profile dicts with
    keys history, depth, reliability, durability, deadline_ns, lifespan_ns, liveliness,
    liveliness_lease_duration_ns, avoid_ros_namespace_conventions (missing = ROS default)."""
    out = []
    for p in profiles:
        out.append({
            "history": p.get("history", "keep_last"),
            "depth": int(p.get("depth", 0)),
            "reliability": p.get("reliability", "reliable"),
            "durability": p.get("durability", "volatile"),
            "deadline": _rmw_time(p.get("deadline_ns", INFINITE_NS)),
            "lifespan": _rmw_time(p.get("lifespan_ns", INFINITE_NS)),
            "liveliness": p.get("liveliness", "automatic"),
            "liveliness_lease_duration": _rmw_time(p.get("liveliness_lease_duration_ns",
                                                         INFINITE_NS)),
            "avoid_ros_namespace_conventions": bool(p.get("avoid_ros_namespace_conventions",
                                                          False)),
        })
    return yaml.safe_dump(out, sort_keys=False) if out else ""


def check_writable(path: Path, overwrite: bool, min_free_bytes: int) -> output.Target:
    """Where the bag goes (bag rules of output.target) and clear start-up errors: a
    directory, an existing file, a missing or unwritable folder, a full disk."""
    try:
        where = output.target(path)
    except RprFlexError as exc:
        raise BagError(str(exc)) from None
    if where.kind == "stdout":
        raise BagError("a bag cannot be written to standard output '-' (give a file name)")
    if where.kind == "stream":
        return where
    if where.exists and not overwrite:
        raise BagError(f"{path} already exists; refusing to overwrite it (ask for it with "
                       "overwrite / --force, or choose another name)")
    folder = where.path.parent
    if not os.access(folder, os.W_OK):
        raise BagError(f"cannot write {path}: folder {folder} is not writable")
    st = os.statvfs(folder)
    free = st.f_bavail * st.f_frsize
    if free < min_free_bytes:
        raise BagError(f"cannot record to {path}: only {free / 2 ** 20:.1f} MiB free on its "
                       f"file system, at least {min_free_bytes / 2 ** 20:.1f} MiB needed")
    return where


class _Counted:
    """A write-only file that counts what it was given: mcap's Writer asks tell() for
    offsets, which a pipe or device cannot answer."""

    def __init__(self, fh):
        self.fh, self.count = fh, 0

    def write(self, data) -> int:
        self.fh.write(data)
        self.count += len(data)
        return len(data)

    def tell(self) -> int:
        return self.count

    def flush(self) -> None:
        self.fh.flush()


@dataclass
class Channel:
    """One topic of the bag: channel id, name, type, offered QoS and messages written."""
    id: int
    topic: str
    type: str
    offered_qos: str
    type_hash: str
    count: int = 0
    stamp: object = field(default=None, repr=False)  # CDR bytes -> ns (schema.stamp_reader)


class BagWriter:
    """One MCAP file; never replaces an existing file unless overwrite=True, and even then
    the old file stays whole until the new one is finished.

    A new file is streamed to its path (a killed recorder leaves what it wrote there, for
    `bag check`); a file that replaces an existing one, and every file with atomic=True
    (recovery output), is written to PATH.<random>.part beside it and renamed over PATH by
    finish(). A device or FIFO is streamed to; a symlink is written through to its target;
    a directory is refused. On a write error nothing is left that holds no message, nor any
    .part of an atomic file (abort())."""

    def __init__(self, path, *, overwrite: bool = False, compression: str = "zstd",
                 chunk_size: int = 2 ** 20, flush_period: float = 0.5,
                 min_free_bytes: int = MIN_FREE_BYTES, atomic: bool = False):
        self.path = Path(path)
        if compression not in COMPRESSION:
            raise BagError(f"compression '{compression}': expected one of {', '.join(COMPRESSION)}")
        where = check_writable(self.path, overwrite, min_free_bytes)
        self._atomic = atomic
        self._target = where.path       # the file renamed over at finish() (tmp files)
        self._created = None            # a regular file this writer made (removed on abort)
        try:
            if where.kind == "stream":
                raw = open(self.path, "ab")
            elif atomic or where.exists:
                fd, tmp = tempfile.mkstemp(prefix=f"{where.path.name}.", suffix=".part",
                                           dir=where.path.parent)
                self._created = Path(tmp)
                os.chmod(tmp, output.fresh_mode(where.path))
                raw = os.fdopen(fd, "wb")
            else:
                raw = open(where.path, "xb")
                self._created = where.path
        except OSError as exc:
            raise BagError(f"cannot create {self.path}: {exc.strerror}") from None
        self._file = raw
        self._failed = False
        self.compression = compression
        self.flush_period = float(flush_period)
        self.channels: dict[tuple[str, str], Channel] = {}  # (topic, type) ->
        self._schemas: dict[tuple[str, str], int] = {}      # (type, definition) -> id
        self._times: list[int] = []  # [first, last] log time
        self._last_flush = time.monotonic()
        self._finished = False
        self._mcap = Writer(_Counted(self._file), chunk_size=chunk_size,
                            compression=COMPRESSION[compression], index_types=INDEXES,
                            enable_data_crcs=True)
        try:
            self._io(lambda: (self._mcap.start(profile="ros2",
                                               library=f"rpr_flex_ros {__version__}"),
                              self._file.flush()))
        except BaseException:
            self.abort()
            raise

    def _io(self, action):
        if self._failed:
            raise BagError(f"writing {self.path} failed earlier; nothing more is written")
        try:
            return action()
        except OSError as exc:
            self._failed = True
            raise BagError(f"writing {self.path} failed: {exc.strerror or exc}"
                           + self._kept()) from None
        except BaseException:
            self._failed = True
            raise

    @property
    def partial(self) -> Path | None:
        """The unfinished file that holds what was written (None: nothing kept)."""
        return self._created

    def _kept(self) -> str:
        if self._created is not None and not self._atomic and self.message_count:
            return f"; what was recorded is in {self._created} (rpr-flex bag check recovers it)"
        return ""

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Add a metadata record (values as strings), flushed at once."""
        self._io(lambda: (self._mcap.add_metadata(name, {k: str(v) for k, v in data.items()}),
                          self._file.flush()))

    def add_topic(self, topic: str, type_name: str, offered_qos: str = "",
                  definition: str | None = None, type_hash: str | None = None) -> Channel:
        """Register a topic's channel, once per topic and type (recovery copies a bag with
        two types on one topic as it is); a schema once per type and definition, which
        with the hash default to the installed .msg / .json files."""
        if (topic, type_name) in self.channels:
            return self.channels[topic, type_name]
        text = schema.definition(type_name) if definition is None else definition
        if (type_name, text) not in self._schemas:
            self._schemas[type_name, text] = self._mcap.register_schema(
                name=type_name, encoding="ros2msg", data=text.encode())
        type_hash = schema.type_hash(type_name) if type_hash is None else type_hash
        cid = self._mcap.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name, text],
            metadata={"offered_qos_profiles": offered_qos, "topic_type_hash": type_hash})
        try:
            stamp = schema.stamp_reader(type_name)
        except BagError:  # no .msg installed (recovering a foreign bag): keep given stamps
            stamp = None
        ch = Channel(cid, topic, type_name, offered_qos, type_hash, stamp=stamp)
        self.channels[topic, type_name] = ch
        return ch

    def write(self, channel: Channel, data: bytes, log_time: int,
              publish_time: int | None = None, sequence: int = 0) -> None:
        """Add one CDR message; publish_time defaults to the message's own stamp."""
        if publish_time is None:
            publish_time = (channel.stamp(data) if channel.stamp else None)
            publish_time = log_time if publish_time is None or publish_time < 0 else publish_time
        self._io(lambda: self._mcap.add_message(channel_id=channel.id, log_time=log_time,
                                                data=data, publish_time=publish_time,
                                                sequence=sequence))
        channel.count += 1
        if self._times:
            self._times = [min(self._times[0], log_time), max(self._times[1], log_time)]
        else:
            self._times = [log_time, log_time]
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """Finish the open chunk and flush once flush_period has passed (bounds SIGKILL loss)."""
        if time.monotonic() - self._last_flush >= self.flush_period:
            self._io(self._mcap.flush)
            self._last_flush = time.monotonic()

    @property
    def message_count(self) -> int:
        """Messages written, all topics."""
        return sum(ch.count for ch in self.channels.values())

    def rosbag2_metadata(self) -> str:
        """serialized_metadata of the rosbag2 record (BagMetadata YAML, version 9)."""
        start, end = self._times or [0, 0]
        name = self.path.name
        topics = [{"topic_metadata": {"name": ch.topic, "type": ch.type,
                                      "serialization_format": "cdr",
                                      "offered_qos_profiles": ch.offered_qos,
                                      "type_description_hash": ch.type_hash},
                   "message_count": ch.count} for ch in self.channels.values()]
        meta = {
            "version": METADATA_VERSION, "storage_identifier": "mcap",
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": topics,
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": end - start},
                       "message_count": self.message_count}],
            "custom_data": {"rpr_flex_ros.version": __version__},
            "ros_distro": ROS_DISTRO,
        }
        return yaml.safe_dump(meta, sort_keys=False)

    def finish(self) -> None:
        """Write the rosbag2 record, summary and indexes, and close the file (idempotent);
        after a write error, abort() instead (the error was raised already)."""
        if self._finished:
            return
        if self._failed:
            self.abort()
            return
        self._finished = True
        try:
            self._io(lambda: self._mcap.add_metadata(
                ROSBAG2_RECORD, {"serialized_metadata": self.rosbag2_metadata()}))
            self._io(self._mcap.finish)
            self._io(lambda: (self._file.flush(), self._fsync()))
            self._close()
            if self._created is not None and self._created != self._target:
                self._io(lambda: os.replace(self._created, self._target))
            self._created = None
        except BaseException:
            self._finished = False
            self.abort()
            raise

    def _fsync(self) -> None:
        if self._created is not None:
            os.fsync(self._file.fileno())

    def _close(self) -> None:
        try:
            self._file.close()
        except OSError:
            pass

    def abort(self) -> None:
        """Close after a failure: remove the file this writer made unless it holds recorded
        messages of a streamed (non-atomic) recording, which `bag check` recovers."""
        if self._finished:
            return
        self._finished = True
        self._close()
        if self._created is not None and (self._atomic or not self.message_count):
            try:
                self._created.unlink()
            except OSError:
                pass
            self._created = None

    def __enter__(self):
        return self

    def __exit__(self, kind, *exc):
        if kind is None:
            self.finish()
        else:
            self.abort()


def package_metadata(manipulator: str = "", parameters: dict | None = None) -> dict[str, str]:
    """The rpr_flex_ros record: package version, manipulator name/path and its parameters."""
    import json
    return {"package_version": __version__, "manipulator": manipulator,
            "parameters": json.dumps(parameters or {}, sort_keys=True)}


def control_metadata(sync: str, law: str, gains: dict[str, float]) -> dict[str, str]:
    """The rpr_flex_ros_control record of a closed-loop run: sync, law and every gain (the
    caller's validated gains, name -> value: the bag knows no control law)."""
    import json
    return {"sync": sync, "law": law, "gains": json.dumps(gains, sort_keys=True)}
