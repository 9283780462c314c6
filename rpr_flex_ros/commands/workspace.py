"""rpr-flex workspace: reachable workspace by the paper's circles (Eqs 1-5) and by sampling."""
from __future__ import annotations

import json

import numpy as np

from . import add_model_args, examples, model_from_args
from .argtypes import image, number


def register(sub) -> None:
    """Add the `workspace` subcommand to the parser."""
    p = sub.add_parser("workspace", help="reachable workspace of a manipulator (Figs 4, 5)",
                       **examples("rpr-flex workspace -m 3rpr --plot workspace.png",
                                  "rpr-flex workspace -m 1rpr --orientation 0 --format json"))
    add_model_args(p)
    p.add_argument("--orientation", type=number(unit="rad"), default=None,
                   help="platform angle phi_p, rad (default: the trajectory's)")
    p.add_argument("--resolution", type=number(0.0, lo_open=True, unit="m"), default=0.002, help="grid spacing, m")
    p.add_argument("--plot", type=image, default=None, metavar="FILE.png", help="write a PNG like Figs 4-5")
    p.add_argument("--format", choices=("table", "json"), default="table")
    p.set_defaults(func=run)


def summary(m, orientation: float, resolution: float) -> dict:
    """Radii, sampled and geometric workspace areas at one orientation, and whether the circle
    stays inside."""
    from ..model.kinematics import geometric_radii, workspace_grid
    from ..model.trajectory import reference
    xs, ys, exact, geometric = workspace_grid(m, orientation, resolution)
    cell = resolution ** 2
    t = np.linspace(0, 1.0 / m.trajectory.frequency if m.trajectory.frequency else 0.0, 361)
    from ..model.kinematics import reachable
    circle_ok = bool(np.all(reachable(m, reference(m, t).pos[:, :2], orientation)))
    return {
        "manipulator": m.name,
        "orientation_rad": orientation,
        "radii_mm": {k: v * 1e3 for k, v in geometric_radii(m).items()},
        "area_sampled_m2": float(exact.sum() * cell),
        "area_geometric_m2": float(geometric.sum() * cell),
        "trajectory_inside": circle_ok,
    }


def run(args) -> int:
    """Print the workspace summary (or JSON); draw it if asked."""
    m = model_from_args(args)
    phi = m.trajectory.orientation if args.orientation is None else args.orientation
    s = summary(m, phi, args.resolution)
    if args.format == "json":
        print(json.dumps(s, indent=2))
    else:
        r = s["radii_mm"]
        print(f"{s['manipulator']}: R1 = {r['R1']:.3f} mm, R2 = {r['R2']:.3f} mm, "
              f"R3 = {r['R3']:.3f} mm (Eqs 1-5)")
        print(f"reachable area at phi_p = {phi:.4f} rad: {s['area_sampled_m2'] * 1e4:.2f} cm^2 "
              f"(sampled), paper's circles: {s['area_geometric_m2'] * 1e4:.2f} cm^2; "
              f"study circle inside: {'yes' if s['trajectory_inside'] else 'NO'}")
    if args.plot:
        from ..study.plots import workspace_figure
        workspace_figure([m], phi, args.plot, args.resolution)
        print(f"wrote {args.plot}")
    return 0
