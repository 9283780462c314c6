"""Offline closed loop: a controller drives the effort-mode simulation at a control rate.

At t_k = k / rate the controller reads the measurement of the state at t_k and its efforts
are held over [t_k, t_k+1] (zero-order hold), exactly as the simulator node does in lockstep.
"""
from __future__ import annotations

from ..errors import ParameterError
from ..model.params import Manipulator
from ..model.solver import Result, Simulation, concatenate, time_grid
from .laws import measure


def closed_loop(m: Manipulator, controller, duration: float, rate: float, *, eta0=None,
                eta_dot0=None) -> Result:
    """Run controller (callable (t, Measurement) -> efforts) in the loop from t = 0 over
    duration at `rate` Hz; the Result has one row per control sample."""
    if not m.effort_mode:
        raise ParameterError("a controller needs actuation.mode = effort "
                             "(e.g. --set actuation.mode=effort)")
    t = time_grid(duration, rate)
    sim = Simulation(m, eta0=eta0, eta_dot0=eta_dot0)
    rows = [sim.current()]
    for t_next in t[1:]:
        u = controller(sim.t, measure(m, sim.y))
        rows.append(sim.advance(t_next, effort=u))
    return concatenate(rows)
