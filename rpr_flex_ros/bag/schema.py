"""ros2msg schema texts and type hashes in rosbag2's layout, from the installed .msg files.

The layout is the one of rosbag2_storage_mcap's message definition cache: the root .msg text,
then for every dependency not yet written, depth-first in sorted order,
"\n" + "=" * 80 + "\nMSG: pkg/Type\n" + its text. Unqualified field types are expanded to the
current package; qualified ones are kept as written.
"""
from __future__ import annotations

import json
import os
import struct
import sys
from functools import lru_cache
from pathlib import Path

from ..errors import BagError

PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                        "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"})
SEPARATOR = "=" * 80
STAMP_TYPES = frozenset({"std_msgs/Header", "builtin_interfaces/Time"})


def split_type(type_name: str) -> tuple[str, str]:
    """'sensor_msgs/msg/JointState' or 'sensor_msgs/JointState' -> ('sensor_msgs', 'JointState')."""
    parts = type_name.split("/")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != "msg"):
        raise BagError(f"message type '{type_name}': expected pkg/msg/Type")
    return parts[0], parts[-1]


def _prefixes() -> list[Path]:
    paths = [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]
    return [Path(p) for p in dict.fromkeys(paths) if p]


def _share_file(pkg: str, name: str, suffix: str) -> Path:
    for prefix in _prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise BagError(f"message definition {pkg}/msg/{name}{suffix} not found under "
                   f"share/ of {', '.join(map(str, _prefixes()))}")


@lru_cache(maxsize=None)
def msg_text(pkg: str, name: str) -> str:
    return _share_file(pkg, name, ".msg").read_text()


def field_types(text: str, pkg: str) -> list[tuple[str, bool]]:
    """(qualified type, is array) of each field of a .msg text, constants skipped."""
    out = []
    for line in text.splitlines():
        decl = line.split("#", 1)[0]
        words = decl.split()
        if len(words) < 2 or "=" in decl.replace("<=", ""):  # blank, comment or constant
            continue
        raw = words[0]
        array = "[" in raw
        base = raw.split("[", 1)[0].split("<=", 1)[0]
        if base in PRIMITIVES:
            out.append((base, array))
        elif base == "Header":
            out.append(("std_msgs/Header", array))
        else:
            out.append((base if "/" in base else f"{pkg}/{base}", array))
    return out


@lru_cache(maxsize=None)
def definition(type_name: str) -> str:
    """Full concatenated ros2msg definition of a type, as rosbag2 writes it."""
    pkg, name = split_type(type_name)
    seen: set[tuple[str, str]] = set()

    def expand(pkg: str, name: str) -> str:
        text = msg_text(pkg, name)
        deps = sorted({t for t, _ in field_types(text, pkg) if t not in PRIMITIVES})
        for dep in deps:
            key = split_type(dep)
            if key not in seen:
                seen.add(key)
                text += f"\n{SEPARATOR}\nMSG: {dep}\n" + expand(*key)
        return text

    return expand(pkg, name)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """RIHS01 type description hash from share/<pkg>/msg/<Type>.json ('' if not installed)."""
    pkg, name = split_type(type_name)
    try:
        data = json.loads(_share_file(pkg, name, ".json").read_text())
    except (BagError, ValueError):
        return ""
    full = f"{pkg}/msg/{name}"
    return next((h["hash_string"] for h in data.get("type_hashes", [])
                 if h.get("type_name") == full), "")


_TIME = struct.Struct("<iI")
_COUNT = struct.Struct("<I")


def _first_field(text: str, pkg: str) -> tuple[str, bool] | None:
    fields = field_types(text, pkg)
    return fields[0] if fields else None


@lru_cache(maxsize=None)
def stamp_reader(type_name: str):
    """Function CDR bytes -> stamp (ns) or None, for types whose first field is a Header or
    Time (offset 4 after the encapsulation header) or an array of such types (the first
    element's stamp); None for other types."""
    pkg, name = split_type(type_name)
    first = _first_field(msg_text(pkg, name), pkg)
    if first is None:
        return None
    ftype, array = first
    if not array and ftype in STAMP_TYPES:
        return lambda data: _stamp(data, 4)
    if array and ftype not in PRIMITIVES:
        inner = _first_field(msg_text(*split_type(ftype)), split_type(ftype)[0])
        if inner and not inner[1] and inner[0] in STAMP_TYPES:
            return lambda data: (_stamp(data, 8) if len(data) >= 16
                                 and _COUNT.unpack_from(data, 4)[0] > 0 else None)
    return None


def _stamp(data: bytes, offset: int) -> int | None:
    if len(data) < offset + 8:
        return None
    sec, nsec = _TIME.unpack_from(data, offset)
    return sec * 1_000_000_000 + nsec
