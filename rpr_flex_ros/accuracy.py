"""The error budget: how far a run may be from the converged solution of the same model.

Integration error is measured at every output sample of the 1 kHz grid (the rate users record
and step at) against a reference integrated at rtol = 1e-12 (REFERENCE), over the paper's
window (0.1 s) and over 2 s (WINDOWS). It is bounded per quantity and window by

- the platform deviation: DEVIATION_BUDGET (1e-7 m over 0.1 s: the paper's figures to the
  fourth decimal of a mm; 1e-6 m over 2 s);
- each actuator load (prescribed: the multipliers of the driving constraints; effort mode:
  the efforts of a control law, which depend on the state) and each link's tip deflection
  rate: the larger of PEAK_FRACTION of that quantity's peak over the window and
  MODEL_FRACTION of the model's own change on it when the link modes go from r to r + 1
  (an order below the model's truncation error, never tighter than 0.1 %).

The model's change is computed (`Budget.of`, two reference runs), never typed in: it is the
size of what the model cannot know, and an integrator asked for much less error than that
pays for digits the model does not have. The errors are maxima of the raw 1 kHz series: no
low-pass (the 830 Hz and 2.6 kHz link-mode clusters alias to ~170 and ~330 Hz there).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from .control.loop import closed_loop
from .model import solver
from .model.params import Manipulator

RATE = 1000.0                    # Hz, the output grid the budget is checked on
WINDOWS = (0.1, 2.0)             # s, from t = 0
DEVIATION_BUDGET = {0.1: 1e-7, 2.0: 1e-6}  # m
PEAK_FRACTION = 1e-3             # -, of a load's or tip rate's peak over the window
MODEL_FRACTION = 0.1             # -, of the model's own change r -> r + 1
REFERENCE = (1e-12, 1e-14)       # rtol, atol (m, rad; per s on rates) of the reference runs
REFERENCE_METHOD = "dop853"
LAW = "pd"                       # the control law of the effort-mode cases


def quantities(res) -> dict[str, tuple[str, np.ndarray]]:
    """{name: (unit, series)} of the budget's quantities of a Result at its samples."""
    m = res.manipulator
    out = {"deviation": ("m", res.deviation)}
    for j, joint in enumerate(m.actuated):
        out[f"load {joint}"] = ("N" if joint.startswith("rho") else "N m", res.actuator[:, j])
    for i in range(m.n):
        out[f"tip rate {i + 1}"] = ("m/s", res.tip_rate[:, i])
    return out


def _samples(res, window: float) -> int:
    """Rows of res within [0, window] (its grid starts at t = 0)."""
    return int(np.searchsorted(res.t, window + 1e-12, side="right"))


def _largest_difference(a, b, window: float) -> dict[str, float]:
    """max |a - b| per quantity over the window (same grid)."""
    k = _samples(a, window)
    if not np.array_equal(a.t[:k], b.t[:k]):
        raise ValueError("the runs compared are not on the same output grid")
    qa, qb = quantities(a), quantities(b)
    return {name: float(np.abs(qa[name][1][:k] - qb[name][1][:k]).max()) for name in qa}


@dataclass(frozen=True)
class Budget:
    """The allowed error per (quantity, window), with what it is made of: the reference's
    peak and the model's own change r -> r + 1 on the same quantity and window."""
    limit: dict      # (quantity, window) -> allowed max |error|
    peak: dict       # (quantity, window) -> max |reference|
    model: dict      # (quantity, window) -> max |reference(r + 1) - reference(r)|
    units: dict      # quantity -> unit

    @classmethod
    def of(cls, reference, refined) -> "Budget":
        """From the reference run (r modes) and the same run with r + 1 modes."""
        limit, peak, model = {}, {}, {}
        series = quantities(reference)
        for window in WINDOWS:
            k = _samples(reference, window)
            change = _largest_difference(reference, refined, window)
            for name, (_, values) in series.items():
                key = (name, window)
                peak[key] = float(np.abs(values[:k]).max())
                model[key] = change[name]
                limit[key] = (DEVIATION_BUDGET[window] if name == "deviation" else
                              max(PEAK_FRACTION * peak[key], MODEL_FRACTION * model[key]))
        return cls(limit, peak, model, {name: unit for name, (unit, _) in series.items()})


def errors(res, reference) -> dict:
    """(quantity, window) -> max |res - reference| over the window's 1 kHz samples."""
    out = {}
    for window in WINDOWS:
        for name, value in _largest_difference(res, reference, window).items():
            out[(name, window)] = value
    return out


def reference_manipulator(m: Manipulator, extra_modes: int = 0) -> Manipulator:
    """m at the reference's method and tolerances, with extra_modes more link modes."""
    rtol, atol = REFERENCE
    return m.replace(solver=replace(m.solver, method=REFERENCE_METHOD, rtol=rtol, atol=atol),
                     model=replace(m.model, modes=m.model.modes + extra_modes))


def stepped(m: Manipulator, duration: float):
    """The run the budget is checked on and its CPU time (s): the stepping API at RATE over
    duration, as the simulator node and the closed loop step it (Simulation.advance per
    sample; bit-identical to a batch run). Prescribed: the built-in reference drives it;
    effort mode: the LAW controller in the loop (control.loop.closed_loop), so the efforts
    depend on the state and enter as a zero-order hold. The Result starts at t = 0."""
    c0 = time.process_time()
    if m.effort_mode:
        res = closed_loop(m, LAW, duration, RATE)
    else:
        sim = solver.Simulation(m)
        rows = [sim.current()]
        rows += [sim.advance(t) for t in solver.time_grid(duration, RATE)[1:]]
        res = solver.concatenate(rows)
    return res, time.process_time() - c0
