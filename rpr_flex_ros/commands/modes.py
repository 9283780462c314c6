"""rpr-flex modes: natural frequencies of the linearised model at a pose (driven locked)."""
from __future__ import annotations

import json

from . import add_model_args, model_from_args


def register(sub) -> None:
    p = sub.add_parser("modes", help="natural frequencies at a pose, driven coordinates locked")
    add_model_args(p)
    p.add_argument("--pose", type=float, nargs=3, default=None, metavar=("X", "Y", "PHI"),
                   help="platform pose x_p (m), y_p (m), phi_p (rad) (default: trajectory start)")
    p.add_argument("--count", type=int, default=None, help="print only the lowest COUNT")
    p.add_argument("--format", choices=("table", "json"), default="table")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..model.minimal import natural_frequencies
    m = model_from_args(args)
    freqs = [float(f) for f in natural_frequencies(m, args.pose)][:args.count]
    where = "start pose" if args.pose is None else f"pose {tuple(args.pose)}"
    if args.format == "json":
        print(json.dumps({"manipulator": m.name, "modes_per_link": m.r, "pose": args.pose,
                          "frequencies_Hz": freqs}, indent=2))
    else:
        print(f"{m.name}, r = {m.r} modes per link, {where}, rho_d, theta_d, phi_p locked:")
        for k, f in enumerate(freqs, 1):
            print(f"  mode {k:>2}: {f:12.4f} Hz")
    return 0
