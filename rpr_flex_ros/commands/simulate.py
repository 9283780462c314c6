"""rpr-flex simulate: one batch run to a CSV time series."""
from __future__ import annotations

import logging
import os
import sys

import numpy as np

from .. import output, schema
from ..control import UPDATE_TIMEOUT
from ..errors import RprFlexError
from . import add_model_args, examples, model_from_args
from .argtypes import number, path


def register(sub) -> None:
    """Add the `simulate` subcommand to the parser."""
    p = sub.add_parser("simulate", help="simulate one manipulator and write a CSV time series",
                       **examples("rpr-flex simulate -m 1rpr --duration 0.05 -o run.csv",
                                  "rpr-flex simulate -m 2rpr --set link.diameter=0.012 "
                                  "--set trajectory.frequency=5"))
    add_model_args(p)
    p.add_argument("--duration", type=number(0.0, lo_open=True, unit="s"), default=0.1,
                   help="simulated time, s (default 0.1)")
    p.add_argument("--rate", type=number(0.0, lo_open=True, unit="Hz"), default=1000.0,
                   help="output samples per second (Hz); with --controller the control rate")
    p.add_argument("--output", "-o", type=path, default=None,
                   help="CSV file, '-' = standard output (default: none); the one-line "
                        "summary goes to stdout, or to stderr when a CSV is written")
    p.add_argument("--controller", default=None, metavar="NAME",
                   help="closed loop (needs actuation.mode=effort) with this controller "
                        "plugin: pd = PD + rigid feedforward, tip = errors measured at the "
                        "platform via the tip deflections, another installed plugin's name "
                        "or module:Class")
    p.add_argument("--gain", dest="gains", action="append", default=[], metavar="KEY=VALUE",
                   help="controller gain, e.g. kp_rho=2e4 (the plugin's Gains: names, units, "
                        "ranges)")
    p.add_argument("--update-timeout", type=number(0.0, unit="s"), default=UPDATE_TIMEOUT,
                   help="wall-clock time one controller update may take before the run "
                        f"ends with exit 2 (a watchdog; default {UPDATE_TIMEOUT:g}, 0 = none)")
    p.add_argument("--debug", action="store_true",
                   help="print the traceback of a controller plugin that fails")
    p.set_defaults(func=run)


def columns(res) -> tuple[list[str], np.ndarray]:
    """Column names (with units) and the table of a Result."""
    m = res.manipulator
    n = m.n
    names = ["t_s", "x_p_m", "y_p_m", "phi_p_rad", "x_ref_m", "y_ref_m", "phi_ref_rad",
             "deviation_m"]
    names += [f"rho_{i}_m" for i in range(1, n + 1)] + [f"theta_{i}_rad" for i in range(1, n + 1)]
    names += [f"w_{i}_l_m" for i in range(1, n + 1)]
    names += [f"lambda_closure_{k}_N" for k in range(1, 2 * n + 1)]
    if m.effort_mode:  # the applied efforts (held over the interval ending at the row)
        names += [f"effort_{j}_{'N' if j.startswith('rho') else 'Nm'}" for j in m.actuated]
    else:
        names += ["actuator_force_N", "actuator_torque_Nm", "platform_torque_Nm"]
    names.append("residual_m")
    lay = res.layout
    data = np.column_stack([
        res.t, res.pose, res.reference, res.deviation,
        res.x[:, [lay.rho(i) for i in range(n)]], res.x[:, [lay.theta(i) for i in range(n)]],
        res.tip_deflection, res.multipliers[:, :2 * n], res.actuator, res.residual])
    return names, data


def write_csv(path: str, res) -> None:
    """Write the run's time series (simulate's columns) as CSV to path."""
    names, data = columns(res)
    if not np.all(np.isfinite(data)):
        raise RprFlexError("refusing to write non-finite values")  # the solver raises first
    with output.open_output(path, "w") as fh:
        np.savetxt(fh, data, delimiter=",", header=",".join(names), comments="", fmt="%.12g")


def _expire(message: str) -> None:
    """A controller update that never returns: this command's one line, exit 2 at once
    (the update cannot be interrupted; nothing of the run is written)."""
    sys.stderr.write(f"rpr-flex simulate: error: {message}\n")
    sys.stderr.flush()
    os._exit(2)


def run(args) -> int:
    """Simulate one manipulator (prescribed, or closed loop with --controller)."""
    from ..model.solver import simulate
    from ..study.paper import result_metrics
    if args.output:
        output.target(args.output)  # a directory or a missing folder: refused before the run
    m = model_from_args(args)
    if args.controller:
        from ..control.loop import closed_loop
        if args.debug:
            logging.basicConfig(level=logging.DEBUG, format="%(message)s")
        res = closed_loop(m, args.controller, args.duration, args.rate,
                          gains=dict(schema.parse_override(g) for g in args.gains),
                          timeout=args.update_timeout, expire=_expire)
    else:
        if args.gains:
            raise RprFlexError("--gain needs --controller")
        res = simulate(m, args.duration, args.rate)
    if args.output:
        write_csv(args.output, res)
    f = result_metrics(res, args.duration)
    print(f"{m.name}: {len(res.t)} samples over {args.duration:g} s; max deviation "
          f"{f['max_deviation_mm']:.4f} mm, mean {f['mean_deviation_mm']:.4f} mm, "
          f"max closure residual {f['max_constraint_residual_m']:.1e} m"
          + (f"; wrote {args.output}" if args.output else ""),
          file=sys.stderr if args.output else sys.stdout)
    return 0
