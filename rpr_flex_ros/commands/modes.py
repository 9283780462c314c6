"""rpr-flex modes: natural frequencies of the linearised model at a pose (driven locked)."""
from __future__ import annotations

import json

from . import add_model_args, examples, model_from_args
from .argtypes import integer, number


def register(sub) -> None:
    """Add the `modes` subcommand to the parser."""
    p = sub.add_parser("modes", help="natural frequencies at a pose, driven coordinates locked",
                       **examples("rpr-flex modes -m 3rpr --pose 0 0 0.785 --count 3",
                                  "rpr-flex modes -m 1rpr --format json"))
    add_model_args(p)
    p.add_argument("--pose", type=number(), nargs=3, default=None, metavar=("X", "Y", "PHI"),
                   help="platform pose x_p (m), y_p (m), phi_p (rad) (default: trajectory start)")
    p.add_argument("--count", type=integer(1), default=None, help="print only the lowest COUNT")
    p.add_argument("--format", choices=("table", "json"), default="table")
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the natural frequencies at the pose (default: the trajectory's start)."""
    from ..model.minimal import natural_frequencies, start_pose
    m = model_from_args(args)
    pose = [float(v) for v in (start_pose(m) if args.pose is None else args.pose)]
    freqs = [float(f) for f in natural_frequencies(m, pose)][:args.count]
    where = ("start pose " if args.pose is None else "pose ") + f"({', '.join(f'{v:g}' for v in pose)})"
    if args.format == "json":
        print(json.dumps({"manipulator": m.name, "modes_per_link": m.r, "pose": pose,
                          "frequencies_Hz": freqs}, indent=2))
    else:
        print(f"{m.name}, r = {m.r} modes per link, {where}, rho_d, theta_d, phi_p locked:")
        for k, f in enumerate(freqs, 1):
            print(f"  mode {k:>2}: {f:12.4f} Hz")
    return 0
