"""`rpr-flex`: the command line. Each subcommand lives in rpr_flex_ros/commands/<name>.py
and provides register(subparsers); errors of the package exit 2 with one line, no traceback.
Only the module of the command given is imported (start-up: a 1 ms `simulate` should cost
little more than Python and numpy); all of them for --help or an unknown command."""
from __future__ import annotations

import argparse
import importlib
import sys

from .errors import RprFlexError

COMMANDS = ("simulate", "compare", "workspace", "sweep", "sweep_report", "modes",  # module names
            "analyze", "replay", "bag", "demo")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="rpr-flex", description="Flexible-link n-RPR manipulators: simulate, compare, analyse.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    argv = sys.argv[1:] if argv is None else argv
    asked = argv[0].replace("-", "_") if argv else None  # sweep-report: sweep_report.py
    for name in (asked,) if asked in COMMANDS else COMMANDS:
        importlib.import_module(f"rpr_flex_ros.commands.{name}").register(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RprFlexError as exc:
        print(f"rpr-flex {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rpr-flex {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
