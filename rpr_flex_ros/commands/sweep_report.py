"""rpr-flex sweep-report: figures and a Markdown summary of a finished sweep."""
from __future__ import annotations

import sys

from . import examples
from .argtypes import path


def register(sub) -> None:
    """Add the `sweep-report` subcommand to the parser."""
    p = sub.add_parser("sweep-report", help="PNG figures and summary.md of a finished sweep",
                       **examples("rpr-flex sweep-report out/sweeps/quick"))
    p.add_argument("directory", type=path, metavar="DIR", help="the sweep's --output directory")
    p.add_argument("--output", "-o", type=path, default=None, metavar="REPORT_DIR",
                   help="where to write the report (default: DIR/report)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Write the figures and summary.md of a finished sweep."""
    from ..sweep import report
    target = args.output or f"{args.directory}/report"
    files = report.write(args.directory, target)
    print(f"wrote {len(files)} files to {target}: {', '.join(sorted(files))}", file=sys.stderr)
    return 0
