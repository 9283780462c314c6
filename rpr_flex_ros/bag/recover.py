"""`bag check`: what a (possibly truncated or damaged) MCAP file holds, and its recovery to a
new, complete file. The file is read record by record and verified (bag/verify.py), so every
chunk finished before a SIGKILL counts and a chunk that fails its CRC check is left out."""
from __future__ import annotations

from pathlib import Path

from ..errors import BagError, quote
from .verify import Scan, scan
from .writer import ROSBAG2_RECORD, BagWriter

__all__ = ["Scan", "scan", "recover"]


def recover(path, output, overwrite: bool = False) -> Scan:
    """Copy every schema, channel, metadata record and message of the verified chunks of
    `path` into a new complete bag `output` (a fresh rosbag2 record is written, the file
    appears only once complete); returns the scan of `path`."""
    path, output = Path(path), Path(output)
    if path.resolve() == output.resolve():
        raise BagError(f"recovery must write a new file, not {path} itself")
    writer: BagWriter | None = None
    topics: dict[int, object] = {}

    def copy(scan_: Scan, ch, msg):
        nonlocal writer
        if writer is None:
            if scan_.foreign:
                raise BagError(f"{path}: {scan_.foreign}: not recovered")
            writer = BagWriter(output, overwrite=overwrite, atomic=True)
            for name, data in scan_.metadata.items():
                if name != ROSBAG2_RECORD:
                    writer.add_metadata(name, data)
        if ch.id not in topics:
            sch = scan_.schemas.get(ch.schema_id)
            if sch is None:
                raise BagError(f"{path}: channel {quote(ch.topic)} has no schema record")
            try:
                definition = sch.data.decode()
            except UnicodeDecodeError:
                raise BagError(f"{path}: the schema of {ch.topic} is not UTF-8 text") from None
            topics[ch.id] = writer.add_topic(
                ch.topic, sch.name, ch.metadata.get("offered_qos_profiles", ""),
                definition=definition, type_hash=ch.metadata.get("topic_type_hash", ""))
        writer.write(topics[ch.id], bytes(msg.data), msg.log_time, msg.publish_time,
                     msg.sequence)

    try:
        result = scan(path, copy)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    if writer is None:
        why = result.error or result.damage or "no messages"
        raise BagError(f"{path}: no complete message to recover ({why})")
    writer.finish()
    return result
