"""User input files and texts (manipulator and SPEC YAML, --set values, bag metadata JSON)
read at bounded cost: regular files only, refused before they are opened (a FIFO would block
the open), a size cap read before parsing, UTF-8 only, YAML aliases limited on
the composed node graph before anything is constructed (a "billion laughs" costs what its
bytes cost), nesting depth bounded. Every refusal is one line naming the file."""
from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import yaml

from .errors import ParameterError, quote

MAX_FILE_BYTES = 1 << 20      # 1 MiB: a manipulator file is ~1 KB, a SPEC a few KB
MAX_NODES = 100_000           # YAML nodes after expanding every alias
MAX_DEPTH = 100               # nesting of mappings and sequences (YAML and JSON)


_KINDS = {stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device",
          stat.S_IFBLK: "a block device", stat.S_IFSOCK: "a socket",
          stat.S_IFDIR: "a directory"}


def _not_regular(mode: int, what: str, path: Path, error):
    kind = _KINDS.get(stat.S_IFMT(mode), "not a regular file")
    return error(f"{what} {path} is {kind}, not a regular file")


def open_regular(path, what: str, error=ParameterError):
    """A binary file object of `path` if it is a regular file, else `error` (one line).

    The only way an input file is opened. The kind is checked before open() (a FIFO's
    open() blocks until a writer comes, with SIGINT and SIGTERM retried past, PEP 475) and
    again on the open descriptor (opened O_NONBLOCK, so a path swapped for a FIFO in between
    cannot block either)."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            raise _not_regular(mode, what, path, error)
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise _not_regular(mode, what, path, error)
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_text(path, what: str, error=ParameterError, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file of at most max_bytes bytes (open_regular)."""
    path = Path(path)
    with open_regular(path, what, error) as fh:
        try:
            data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    if len(data) > max_bytes:
        raise error(f"{what} {path} is larger than the {max_bytes // 1024} KiB limit")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {path} is not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                    f"offset {exc.start})") from None


def _expanded_size(node, limit: int, where: str, error) -> None:
    """Refuse a composed YAML graph whose expansion (every alias copied out) exceeds limit
    nodes or MAX_DEPTH levels, or that refers to itself; O(distinct nodes) with a memo."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(n, depth: int) -> int:
        if depth > MAX_DEPTH:
            raise error(f"{where}: nested deeper than {MAX_DEPTH} levels")
        key = id(n)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise error(f"{where}: an alias refers to its own anchor (a recursive structure)")
        total = 1
        if isinstance(n, (yaml.SequenceNode, yaml.MappingNode)):
            active.add(key)
            items = n.value if isinstance(n, yaml.SequenceNode) else \
                [part for pair in n.value for part in pair]
            for child in items:
                total += size(child, depth + 1)
                if total > limit:
                    raise error(f"{where}: more than {limit} values once its YAML aliases are "
                                f"expanded (an alias bomb?)")
            active.discard(key)
        sizes[key] = total
        return total

    size(node, 0)


def parse_yaml(text: str, where: str, error=ParameterError):
    """yaml.safe_load with the alias/size/depth bounds; YAML errors as one line."""
    loader = None
    try:
        loader = yaml.SafeLoader(text)  # checks the characters at once
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, MAX_NODES, where, error)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or exc.__class__.__name__
        raise error(f"{where}: not valid YAML ({quote(str(problem))[1:-1]}{at})") from None
    except RecursionError:
        raise error(f"{where}: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml(path, what: str, error=ParameterError):
    """The parsed content of a YAML file (see read_text and parse_yaml)."""
    return parse_yaml(read_text(path, what, error), f"{what} {path}", error)


def parse_json(text: str, where: str, error=ParameterError):
    """json.loads; errors (also nesting beyond the recursion limit) as one line."""
    try:
        return json.loads(text)
    except ValueError as exc:
        raise error(f"{where}: not valid JSON ({quote(str(exc))[1:-1]})") from None
    except RecursionError:
        raise error(f"{where}: nested too deeply") from None
