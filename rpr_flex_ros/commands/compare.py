"""rpr-flex compare: the paper's three-manipulator study, offline, beside the paper's figures."""
from __future__ import annotations

import json
import sys

from ..errors import RprFlexError
from . import examples
from .argtypes import number


def register(sub) -> None:
    """Add the `compare` subcommand to the parser."""
    p = sub.add_parser("compare", help="the paper's study: 1-, 2-, 3-RPR side by side",
                       **examples("rpr-flex compare",
                                  "rpr-flex compare --set trajectory.frequency=5 --format json"))
    p.add_argument("--duration", type=number(0.0, lo_open=True, unit="s"), default=None,
                   help="window, s (default: each manipulator's study.window, 0.1 s)")
    p.add_argument("--format", choices=("table", "json"), default="table")
    p.add_argument("--modes", type=int, default=None, help="assumed modes per link r (0..6; 0 = rigid links)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter of all three manipulators")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the paper's study offline; print the table beside the paper (or JSON)."""
    from ..model import params
    from ..model.solver import check_samples
    from ..study import paper
    from ..study.report import table
    from . import overrides_from_args

    def progress(name, figures):
        print(f"  {name}: max deviation {figures['max_deviation_mm']:.4f} mm", file=sys.stderr)

    overrides = overrides_from_args(args)
    papers, plan = {}, []
    for name in params.MANIPULATORS:  # every request checked before the first line is printed
        try:
            m = params.load(name, overrides, args.modes)
            window = args.duration if args.duration is not None else m.study.window
            check_samples(window, paper.STUDY_RATE)
        except RprFlexError as exc:
            raise type(exc)(f"{name}: {exc}") from None
        papers[name] = paper.differences(name, m, window)
        plan.append(f"{name}: {paper.describe_trajectory(m)}, {window * 1e3:g} ms"
                    + ("" if papers[name] else " (the paper's study)"))
    print("\n".join(plan), file=sys.stderr)
    results = paper.run(args.duration, overrides=overrides, modes=args.modes, progress=progress)
    if args.format == "json":
        json.dump(results, sys.stdout, indent=2)
        print()
    else:
        print(table({name: paper.beside_paper(r, {} if papers[name] else paper.PAPER[name],
                                              papers[name]) for name, r in results.items()}))
    return 0
