r"""ros2msg schema texts and type hashes in rosbag2's layout, from the installed .msg files.

The layout is the one of rosbag2_storage_mcap's message definition cache: the root .msg text,
then for every dependency not yet written, depth-first in sorted order,
"\n" + "=" * 80 + "\nMSG: pkg/Type\n" + its text. Unqualified field types are expanded to the
current package; qualified ones are kept as written.
"""
from __future__ import annotations

import json
import os
import re
import struct
import sys
from functools import lru_cache
from pathlib import Path

from .. import topics
from ..errors import BagError, quote

PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                        "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"})
SEPARATOR = "=" * 80
STAMP_TYPES = frozenset({"std_msgs/Header", "builtin_interfaces/Time"})


_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_PART = re.compile(_NAME)
# What a bag's reader may import and decode: pkg/msg/Name, a ROS 2 package and message name
PACKAGE = re.compile(r"[a-z][a-z0-9_]*")
MESSAGE_TYPE = re.compile(rf"{PACKAGE.pattern}/msg/[A-Z][A-Za-z0-9]*")


def split_type(type_name: str) -> tuple[str, str]:
    """'sensor_msgs/msg/JointState' or 'sensor_msgs/JointState' -> ('sensor_msgs',
    'JointState'); BagError unless both are names (never a path: files are found by them)."""
    parts = type_name.split("/")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != "msg") \
            or not all(_PART.fullmatch(p) for p in parts):
        raise BagError(f"message type {quote(type_name)}: expected pkg/msg/Type")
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
    """The text of the installed message definition pkg/msg/name.msg."""
    return _share_file(pkg, name, ".msg").read_text()


def _fields(text: str, pkg: str) -> list[tuple[str, str, str]]:
    """(qualified type, its bounds and array suffix, name) of each field of a .msg text;
    constants, comments and default values skipped. Types as pkg/Type (Header:
    std_msgs/Header, unqualified ones in `pkg`)."""
    out = []
    for line in text.splitlines():
        decl = line.split("#", 1)[0]
        words = decl.split()
        if len(words) < 2 or "=" in decl.replace("<=", ""):  # blank, comment or constant
            continue
        base = re.match(r"[^\[<]*", words[0]).group()
        suffix = words[0][len(base):]
        if base == "Header":
            base = "std_msgs/Header"
        elif base not in PRIMITIVES:
            base = "/".join(split_type(base if "/" in base else f"{pkg}/{base}"))
        out.append((base, suffix, words[1]))
    return out


def field_types(text: str, pkg: str) -> list[tuple[str, bool]]:
    """(qualified type, is array) of each field of a .msg text, constants skipped."""
    return [(ftype, "[" in suffix) for ftype, suffix, _ in _fields(text, pkg)]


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


def layout(text: str, type_name: str) -> dict[str, tuple]:
    """A concatenated ros2msg definition (rosbag2's layout) -> {pkg/Type: its fields} of the
    type and of each MSG: section: what its CDR bytes mean, comments and constants aside."""
    pkg, name = split_type(type_name)
    root, *deps = re.split(rf"^[ \t]*{SEPARATOR}[ \t]*$", text, flags=re.M)
    out = {f"{pkg}/{name}": tuple(_fields(root, pkg))}
    for section in deps:
        head, _, body = section.strip().partition("\n")
        if not head.startswith("MSG: "):
            raise BagError(f"a section of the definition of {type_name} does not start with "
                           f"MSG: pkg/Type (it starts {quote(head)})")
        dpkg, dname = split_type(head[5:].strip())
        out[f"{dpkg}/{dname}"] = tuple(_fields(body, dpkg))
    return out


@lru_cache(maxsize=None)
def _installed_layout(type_name: str) -> dict[str, tuple]:
    return layout(definition(type_name), type_name)


def _describe(fields) -> str:
    if fields is None:
        return "nothing"
    return quote("; ".join(f"{t}{suffix} {n}" for t, suffix, n in fields) or "no fields")


def contract_packages() -> frozenset[str]:
    """The message packages of every topic of the contract (topics.py)."""
    return frozenset(t.type.split("/")[0] for t in vars(topics).values()
                     if isinstance(t, topics.Topic))


def check(type_name: str, data: bytes, packages) -> None:
    """Refuse (BagError, one line) a bag's schema unless its name is pkg/msg/Name of one of
    `packages` and its definition lays out the installed type's fields, so that importing
    the type, decoding by the bag's definition and republishing its bytes all mean the same;
    a name is only ever imported after this."""
    if not MESSAGE_TYPE.fullmatch(type_name):
        raise BagError(f"schema name {quote(type_name)} is not a message type pkg/msg/Name")
    pkg = type_name.split("/")[0]
    if pkg not in packages:
        raise BagError(f"message type {quote(type_name)}: package {quote(pkg)[1:-1]} is not "
                       f"one of the message packages allowed ({', '.join(sorted(packages))})")
    try:
        theirs = layout(data.decode("utf-8"), type_name)
    except UnicodeDecodeError:
        raise BagError(f"the definition of {type_name} is not UTF-8 text") from None
    ours = _installed_layout(type_name)
    for key in [*ours, *(k for k in theirs if k not in ours)]:  # the type itself first
        if theirs.get(key) != ours.get(key):
            raise BagError(f"the bag's definition of {type_name} is not the installed one: "
                           f"it gives {key} {_describe(theirs.get(key))}, installed "
                           f"{_describe(ours.get(key))}")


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
