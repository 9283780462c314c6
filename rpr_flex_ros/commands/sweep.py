"""rpr-flex sweep: an operating-condition study from a SPEC, local pool or Dask cluster."""
from __future__ import annotations

import sys

from . import examples
from ..output import check_name
from .argtypes import integer, path, scheduler


def register(sub) -> None:
    """Add the `sweep` subcommand to the parser."""
    p = sub.add_parser("sweep", help="run a parameter sweep from a SPEC YAML (local pool or Dask)",
                       **examples("rpr-flex sweep msg_config/studies/quick.yaml --report",
                                  "rpr-flex sweep msg_config/studies/quick.yaml --resume"))
    p.add_argument("spec", metavar="SPEC.yaml", help="sweep specification (msg_config/studies/)")
    p.add_argument("--workers", type=integer(1), default=None,
                   help="local worker processes (default: the usable cores; 1 = in-process)")
    p.add_argument("--scheduler", type=scheduler, default=None, metavar="ADDRESS",
                   help="Dask distributed scheduler, e.g. tcp://127.0.0.1:8786 (default: local)")
    p.add_argument("--output", "-o", type=path, default=None, metavar="DIR",
                   help="result directory (default: out/sweeps/<spec name>)")
    p.add_argument("--resume", action="store_true",
                   help="continue a sweep in DIR, computing only the points not stored")
    p.add_argument("--report", nargs="?", const="", default=None, metavar="REPORT_DIR",
                   help="write the report when done (default REPORT_DIR: DIR/report)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    """Check the SPEC, run its points (pool or Dask), store them, report if asked."""
    from ..sweep import runner, spec as spec_mod
    spec = spec_mod.load(args.spec)
    runner.check_workers(args.workers)
    output = check_name(args.output or f"out/sweeps/{spec.name}")  # a SPEC's name: too
    print(f"{spec.name}: {len(spec.points)} points ({', '.join(spec.manipulators)}; "
          f"{len(spec.axes)} axes), {spec.duration:g} s at {spec.rate:g} Hz each -> {output}",
          file=sys.stderr)
    s = runner.run(spec, output, args.workers, args.scheduler, args.resume, not args.quiet)
    print(f"{spec.name}: {s['computed']} computed ({s['failed']} failed), {s['stored_before']} "
          f"already stored; {s['seconds']:.1f} s on {s['backend']} (+{s['setup_s']:.1f} s setup), "
          f"{s['points_per_s']:.2f} simulations/s; {s['rows']} rows in {output}/results.parquet",
          file=sys.stderr)
    if args.report is not None:
        from ..sweep import report
        target = args.report or f"{output}/report"
        report.write(output, target)
        print(f"report: {target}/summary.md", file=sys.stderr)
    return 0
