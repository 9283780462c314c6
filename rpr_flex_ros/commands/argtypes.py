"""argparse type functions: every option value of `rpr-flex` is checked here, as it is parsed,
so NaN, infinities, out-of-range numbers and empty paths end in exit 2 with one line
("argument --rate: inf is not a finite number") before any work or allocation. Only the
parsing of a command-line text is here; ranges are checked by schema.check_range."""
from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from .. import output, schema
from ..errors import OutputError, ParameterError


def _in_range(value, text: str, lo, hi, lo_open: bool, unit: str):
    """value, or argparse's error with the schema's range message (one range style)."""
    try:
        schema.check_range(value, lo, hi, lo_open=lo_open, unit=unit, what=text)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           unit: str = ""):
    """A finite float in [lo, hi] (lo excluded when lo_open)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text} is not a finite number")
        return _in_range(value, text, lo, hi, lo_open, unit)
    parse.__name__ = "number"
    return parse


def integer(lo: int | None = None, hi: int | None = None):
    """An int in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        return _in_range(value, text, lo, hi, False, "")
    parse.__name__ = "integer"
    return parse


def path(text: str) -> str:
    """A non-empty path (an empty -o '' would silently mean the current folder or nothing)
    that the file system can name (output.check_name)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path is not a file name")
    try:
        return output.check_name(text)
    except OutputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


SCHEDULER = re.compile(r"^(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+)(?::\d{1,5})?/?$")


def scheduler(text: str) -> str:
    """A Dask scheduler address, [SCHEME://]HOST[:PORT] (e.g. tcp://127.0.0.1:8786)."""
    if not SCHEDULER.match(text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a scheduler address: expected [SCHEME://]HOST[:PORT], "
            f"e.g. tcp://127.0.0.1:8786")
    return text


def image(text: str) -> str:
    """A figure file whose extension matplotlib can write (png, pdf, svg, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase
    known = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(path(text)).suffix.lstrip(".").lower()
    if suffix not in known:
        raise argparse.ArgumentTypeError(
            f"{text!r}: unknown image extension '.{suffix}' (known: {', '.join(sorted(known))})")
    return text
