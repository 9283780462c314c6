"""`rpr-flex`: the command line. Each subcommand lives in rpr_flex_ros/commands/<name>.py
and provides register(subparsers); errors of the package exit 2 with one line, no traceback.
Only the module of the command given is imported (start-up: a 1 ms `simulate` should cost
little more than Python and numpy); all of them for --help or an unknown command."""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from .errors import RprFlexError

COMMANDS = ("simulate", "compare", "workspace", "sweep", "sweep_report", "modes",  # module names
            "analyze", "replay", "bag", "demo", "closedloop")


class Parser(argparse.ArgumentParser):
    """Usage errors in one line (the standard of the package), exit 2; subparsers inherit it."""

    def error(self, message: str):
        """Print the one-line usage error and exit 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _stdout_closed() -> int:
    """A reader that stopped early (`| head`): quiet, like other Unix tools (128 + SIGPIPE)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())  # the interpreter's final flush must not fail again
    return 141


def main(argv: list[str] | None = None) -> int:
    """Run `rpr-flex` with argv (default: the command line); the exit code."""
    parser = Parser(
        prog="rpr-flex", description="Flexible-link n-RPR manipulators: simulate, compare, analyse.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    argv = sys.argv[1:] if argv is None else argv
    asked = argv[0].replace("-", "_") if argv else None  # sweep-report: sweep_report.py
    for name in (asked,) if asked in COMMANDS else COMMANDS:
        importlib.import_module(f"rpr_flex_ros.commands.{name}").register(sub)
    args = parser.parse_args(argv)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # here, so a closed pipe is caught below, not at interpreter exit
        return code
    except RprFlexError as exc:
        print(f"rpr-flex {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rpr-flex {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return _stdout_closed()


if __name__ == "__main__":
    sys.exit(main())
