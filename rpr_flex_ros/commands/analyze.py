"""rpr-flex analyze: figures of recorded bags beside the paper's, plots and a Markdown report."""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from . import examples
from .argtypes import number, path


def register(sub) -> None:
    """Add the `analyze` subcommand to the parser."""
    p = sub.add_parser("analyze", help="error analysis of recorded bags (no ROS needed)",
                       **examples("rpr-flex analyze bags/1rpr.mcap bags/3rpr.mcap --format json",
                                  "rpr-flex analyze bags/3rpr.mcap --report out/analysis/report.md"))
    p.add_argument("bags", nargs="+", metavar="BAG", help="MCAP bags of the pipeline")
    p.add_argument("--format", choices=("table", "json"), default="table")
    p.add_argument("--window", type=number(0.0, lo_open=True, unit="s"), default=None,
                   help="s from t = 0 (default: each run's study window, the paper's 100 ms)")
    p.add_argument("--plots", type=path, default=None, metavar="DIR", help="write the PNG figures here")
    p.add_argument("--report", type=path, default=None, metavar="FILE.md",
                   help="write a Markdown report (figures beside it unless --plots)")
    p.set_defaults(func=run)


def plain(value):
    """JSON-ready: NaN (a figure the topics do not carry) -> null."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain(v) for v in value]
    return None if isinstance(value, float) and math.isnan(value) else value


def report(runs, results, report_path, plots_dir, *, title, intro, offline=None,
           compare=None) -> dict:
    """Figures (plots_dir, default the report's folder) and the report; -> figure files."""
    from ..study import analysis, report as md
    folder = Path(plots_dir or Path(report_path).parent)
    figs = analysis.figures(runs, folder)
    if report_path:
        rel = Path(os.path.relpath(folder, Path(report_path).parent))
        md.write(report_path, md.markdown(results, {k: str(rel / v) for k, v in figs.items()},
                                          title=title, intro=intro, offline=offline,
                                          compare=compare))
    return figs


def run(args) -> int:
    """Analyse the bags; print the table (or JSON), write plots and report if asked."""
    from ..study import analysis
    from ..study.report import actuation_line, closed_loop_table, table
    runs, results = analysis.analyze(args.bags, args.window)
    for r in results.values():  # what the figures leave out, named beside them
        for warning in r.get("warnings", []):
            print(f"rpr-flex analyze: warning: {warning}", file=sys.stderr)
    if args.format == "json":
        print(json.dumps(plain(results), indent=2))
    else:
        print(table(results))
        closed = [{"manipulator": key, "law": r["actuation"].get("law", "-"),
                   "samples_missing": r["samples_missing"], **r["closed_loop"]}
                  for key, r in results.items() if "closed_loop" in r]
        for key, r in results.items():
            if "actuation" in r:
                print(f"{key}: {actuation_line(r['actuation'])}")
        if closed:
            print("\nclosed loop (first columns over the window, the rest over the whole run; "
                  "residual: from the reference at rest to the end)")
            print(closed_loop_table(closed))
    if args.plots or args.report:
        report(runs, results, args.report, args.plots, title="Recorded runs beside the paper",
               intro="Figures measured from the bags " + ", ".join(f"`{b}`" for b in args.bags)
               + " (platform pose against the reference at equal stamps).")
    return 0
