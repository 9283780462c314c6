"""Offline closed loop: a controller plugin drives the effort-mode simulation at a rate.

At t_k = k / rate the plugin reads the state at t_k (what the simulator would publish, of
the kinds it reads) and its efforts are held over [t_k, t_k+1] (zero-order hold), exactly
as the simulator node does in lockstep. The plugin runs behind the guarded runner
(control.runner), as in every other loop.
"""
from __future__ import annotations

from ..errors import ParameterError
from ..model.params import Manipulator
from ..model.solver import Result, Simulation, concatenate, time_grid
from ..model.trajectory import Plan
from .loading import configured
from .plugin import Sensors
from .runner import UPDATE_TIMEOUT, Runner, exit_at_once


def closed_loop(m: Manipulator, controller: str, duration: float, rate: float, *,
                gains: dict | None = None, plan: Plan | None = None, eta0=None,
                eta_dot0=None, timeout: float = UPDATE_TIMEOUT, log=None,
                expire=exit_at_once) -> Result:
    """Run the plugin `controller` (pd, tip, an entry point name or module:Class) with
    gains {name: value} along plan (default m's own) in the loop from t = 0 over duration
    at `rate` Hz; the Result has one row per control sample. timeout, log, expire: the
    runner's (watchdog limit in s, logger, what ends a run whose update never returns)."""
    if not m.effort_mode:
        raise ParameterError("a controller needs actuation.mode = effort "
                             "(e.g. --set actuation.mode=effort)")
    t = time_grid(duration, rate)
    plugin = configured(m, controller, gains, rate=rate, plan=plan, log=log)
    runner = Runner(plugin, controller, timeout=timeout, log=log, expire=expire,
                    real_time=False)
    sensors = Sensors(m, plugin.reads)
    sim = Simulation(m, eta0=eta0, eta_dot0=eta_dot0)
    rows = [sim.current()]
    try:
        for t_next in t[1:]:
            rows.append(sim.advance(t_next, effort=runner(sim.t, sensors(sim.y))))
    finally:
        runner.close()
    return concatenate(rows)
