"""rpr-flex compare: the paper's three-manipulator study, offline, beside the paper's figures."""
from __future__ import annotations

import json
import sys


def register(sub) -> None:
    p = sub.add_parser("compare", help="the paper's study: 1-, 2-, 3-RPR side by side")
    p.add_argument("--duration", type=float, default=None,
                   help="window, s (default: each manipulator's study.window, 0.1 s)")
    p.add_argument("--format", choices=("table", "json"), default="table")
    p.add_argument("--modes", type=int, default=None, help="assumed modes per link r (0..6; 0 = rigid links)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter of all three manipulators")
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import study
    from . import overrides_from_args

    def progress(name, figures):
        print(f"  {name}: max deviation {figures['max_deviation_mm']:.4f} mm", file=sys.stderr)

    print("simulating the paper's study (Eq 22 circle, 30 mm at 10 Hz) ...", file=sys.stderr)
    results = study.run(args.duration, overrides=overrides_from_args(args), modes=args.modes,
                        progress=progress)
    if args.format == "json":
        json.dump(results, sys.stdout, indent=2)
        print()
    else:
        print(study.table(results))
    return 0
