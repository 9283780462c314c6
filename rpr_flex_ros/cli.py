"""`rpr-flex`: the command line. Each subcommand lives in rpr_flex_ros/commands/<name>.py
and provides register(subparsers); errors of the package exit 2 with one line, no traceback."""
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
    for name in COMMANDS:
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
