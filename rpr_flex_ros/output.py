"""Where every output goes (CSV, JSON, Markdown, PNG, Parquet, YAML, recovered bags): one
writer that never damages what is at the path.

- `-`, or a path that is (or leads to) a device, FIFO or socket, or a /proc file descriptor
  such as /dev/stdout: streamed to, nothing renamed or removed there.
- a regular file or an absent path (a symlink is followed to its target, which is written,
  not the link): a temporary file in the target's folder, flushed, fsynced and renamed over
  the target, so a reader sees the old file or the whole new one, never half of either.
- a directory: refused before anything is written.

Any failure (full disk, permissions, an error of the caller while writing) removes the
temporary file and raises OutputError naming the path and the reason.
"""
from __future__ import annotations

import os
import stat
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from .errors import OutputError, quote

STDOUT = "-"
_HOPS = 40  # symlinks followed at most (the kernel's own limit)


@dataclass(frozen=True)
class Target:
    """kind: 'stdout' | 'stream' (device, FIFO, socket, /proc fd) | 'file' (regular or
    absent, written atomically at `path`, the symlink-resolved target)."""
    kind: str
    path: Path
    exists: bool = False


def _through_proc(path: str) -> bool:
    """Does the path or its symlink chain pass through /proc (e.g. /dev/stdout ->
    /proc/self/fd/1)? Such a link names an open file of a process, not a place to rename to."""
    p = os.path.abspath(path)
    for _ in range(_HOPS):
        parent = os.path.realpath(os.path.dirname(p))
        p = os.path.join(parent, os.path.basename(p))
        if p.startswith("/proc/"):
            return True
        if not os.path.islink(p):
            return False
        p = os.path.join(parent, os.readlink(p))
    return False


def _limit(path: str, name: str, default: int) -> int:
    """os.pathconf `name` of the nearest folder of `path` that exists."""
    folder = os.path.dirname(os.path.abspath(path))
    while True:
        try:
            return os.pathconf(folder, name)
        except OSError:
            if folder == os.path.dirname(folder):
                return default
            folder = os.path.dirname(folder)


def check_name(path) -> str:
    """The path's text if the file system can name it, else OutputError (one line): an
    empty path, a part longer than its NAME_MAX bytes (255 on Linux), a path longer than
    PATH_MAX. Every output path goes through here before anything is looked up or made."""
    text = os.fspath(path)
    if not text:
        raise OutputError("output path is empty")
    longest = max(Path(text).parts, key=lambda part: len(os.fsencode(part)))
    name_max = _limit(text, "PC_NAME_MAX", 255)
    if len(os.fsencode(longest)) > name_max:
        raise OutputError(f"{quote(text)}: its name {quote(longest)} is "
                          f"{len(os.fsencode(longest))} bytes long, over the file system's "
                          f"limit of {name_max}")
    path_max = _limit(text, "PC_PATH_MAX", 4096)
    if len(os.fsencode(os.path.abspath(text))) >= path_max:
        raise OutputError(f"{quote(text)}: the path is longer than the file "
                          f"system's limit of {path_max} bytes")
    return text


def target(path) -> Target:
    """Classify an output path (OutputError for a directory or a name that cannot be)."""
    text = os.fspath(path)
    if text == STDOUT:
        return Target("stdout", Path(STDOUT))
    check_name(text)
    try:
        st = os.stat(text)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise OutputError(f"cannot write {text}: folder {os.path.dirname(text)} does not "
                          f"exist (a part of it is a file)") from None
    except OSError as exc:
        raise OutputError(f"cannot write {text}: {exc.strerror}") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(f"cannot write {text}: it is a directory (give a file name)")
    if st is not None and not stat.S_ISREG(st.st_mode) or _through_proc(text):
        return Target("stream", Path(text), st is not None)
    real = Path(os.path.realpath(text))
    if not real.parent.is_dir():
        raise OutputError(f"cannot write {text}: folder {real.parent} does not exist")
    return Target("file", real, st is not None)


def fresh_mode(existing: Path) -> int:
    """Permissions for the new file: those of the file it replaces, else 0666 & ~umask."""
    try:
        return stat.S_IMODE(existing.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextmanager
def open_output(path, mode: str = "w"):
    """A file object for `path` (mode 'w' text or 'wb' binary), see the module docstring."""
    if mode not in ("w", "wb"):
        raise ValueError(f"mode {mode!r}: 'w' or 'wb'")  # programming error
    where = target(path)
    text = os.fspath(path)
    if where.kind == "stdout":
        fh = sys.stdout if mode == "w" else sys.stdout.buffer
        try:
            yield fh
            fh.flush()
        except OSError as exc:
            raise OutputError(f"cannot write to standard output: {exc.strerror}") from None
        return
    if where.kind == "stream":
        try:
            with open(text, mode.replace("w", "a")) as fh:  # append: never truncate what a
                yield fh                                     # /dev/stdout redirect points to
        except OSError as exc:
            raise OutputError(f"cannot write {text}: {exc.strerror}") from None
        return
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{where.path.name}.", suffix=".part",
                                   dir=where.path.parent)
        os.chmod(tmp, fresh_mode(where.path))
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, where.path)
        tmp = None
    except OSError as exc:
        raise OutputError(f"cannot write {text}: {exc.strerror or exc}") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def write_text(path, text: str) -> None:
    """Write text to path (open_output: never half a file over the old one)."""
    with open_output(path, "w") as fh:
        fh.write(text)


def write_bytes(path, data: bytes) -> None:
    """Write bytes to path (open_output: never half a file over the old one)."""
    with open_output(path, "wb") as fh:
        fh.write(data)


def _check_folder(folder: Path) -> None:
    """OutputError unless `folder` is a directory or can be made one: its name can be, the
    nearest part of it that exists is a writable directory."""
    check_name(folder)
    part = folder
    while True:
        try:
            st = os.stat(part)
        except FileNotFoundError:
            if part == part.parent:
                return
            part = part.parent
            continue
        except NotADirectoryError:
            raise OutputError(f"cannot create folder {folder}: a part of it is a file") from None
        except OSError as exc:
            raise OutputError(f"cannot create folder {folder}: {exc.strerror}") from None
        if not stat.S_ISDIR(st.st_mode):
            raise OutputError(f"cannot write into {folder}: {part} exists and is not a "
                              f"directory")
        if part != folder and not os.access(part, os.W_OK | os.X_OK):
            raise OutputError(f"cannot create folder {folder}: {part} is not writable")
        return


def make_dir(*paths) -> Path:
    """Folders for outputs (created with their parents), each checked before any is made:
    OutputError (one line) if one cannot be, and then none was created. -> the first."""
    folders = [Path(p) for p in paths]
    for folder in folders:
        _check_folder(folder)
    for folder in folders:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise OutputError(f"cannot write into {folder}: it exists and is not a "
                              f"directory") from None
        except OSError as exc:
            raise OutputError(f"cannot create folder {folder}: {exc.strerror}") from None
    return folders[0]


def open_log(path, *folders):
    """A log file written as it goes (a failed run keeps its log; not atomic), opened once
    it, its folder and `folders` (the run's outputs) are all known possible, and only then
    made: OutputError (one line) if one cannot be, and nothing is made."""
    path = Path(path)
    check_name(path)
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise OutputError(f"cannot write log {path}: it exists and is not a regular file")
    except FileNotFoundError:
        pass
    except OSError as exc:
        raise OutputError(f"cannot write log {path}: {exc.strerror}") from None
    make_dir(path.parent, *folders)
    try:
        return open(path, "w")
    except OSError as exc:
        raise OutputError(f"cannot write log {path}: {exc.strerror}") from None
