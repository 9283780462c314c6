"""Integration over a grid of output times, with projection onto the constraints.

One compiled call (rpr_run, kernel/run.c) integrates any number of output intervals
[t_k, t_k+1] with the method named in the run options (the kernel's table of integrators,
_clib.METHODS: dop853 ...); the moving constraints are given as samples (pos, vel, acc) at the
grid times and interpolated by a quintic per interval that matches them at both ends (so the
drive is C2). The batch API fills a Grid with the whole run, the stepping API keeps a Grid of
two times and passes one interval at a time, carrying the step size: both give bit-identical
results on the same grid.

DOP853 (kernel/dop853.c): step-size control and error norm of scipy.integrate.DOP853
(Hairer's 5th/3rd-order combined estimate). After each accepted step the state is projected
onto Phi = 0 and Phi_q qd = v_drive (drift control), so the closure residual stays at
rounding level.

Radau IIA (kernel/radau5.c): implicit, order 5, simplified Newton with a finite-difference
Jacobian and LU factors reused across steps, the same projection. Its Jacobian, factors and
step history are the method's memory (`new_memory`), owned by the caller and shared by every
Grid of one Simulation, so stepping and batch stay bit-identical for it too.

Output times are step ends, for every method: the drive is a quintic per output interval, a
step never crosses an output time, and the state, multipliers and closure residual there are
those of a projected step end (no interpolation). A finer grid caps the step at its interval:
a 10 kHz grid moves the 1 kHz samples of the undamped 3-RPR by about 1 % of the error budget
(DOP853; Radau 0.2 %), checked within it by test_accuracy, and costs more where the steps
were longer than 0.1 ms (docs/performance.md; benchmarks/bench_accuracy.py --output-rates).
DOP853's dense output would decouple the two at the price of unprojected output states and
one more right-hand side per sample for the multipliers; the budget holds without it.

A held effort (zero-order hold, Simulation.advance in effort mode) jumps at output times
only, so every step sees a smooth forcing: DOP853 evaluates its first stage anew at each
interval's start; Radau keeps its Jacobian (the efforts enter Q additively: J does not
change), its factors and its step size, and starts Newton from the last collocation
polynomial (two iterations after a jump as elsewhere). Nothing is lost at a jump; a closed
loop costs Radau more than a smooth drive because the jumps excite the 2.6 kHz link-mode
cluster, which it resolves at its tolerance (measured on the damped 3-RPR: ~500 x the
1.5-5 kHz content of the same efforts interpolated C2, ~8 steps per ms against ~5).
"""
from __future__ import annotations

import ctypes

import numpy as np

from . import _clib as C
from .dynamics import Packed, accelerations, workspace_size

STATUS = C.STATUS
OK, STROKE, DRIFT = STATUS["ok"], STATUS["stroke"], STATUS["drift"]
STATUS_TEXT = {
    STATUS["singular"]: "the KKT system became singular or the state non-finite",
    STATUS["step_underflow"]: "the step size fell below its floor",
    STATUS["too_many_steps"]: "the step budget of the interval was exhausted",
    STROKE: "a chain left its stroke 0 <= rho_i <= l",
    DRIFT: "the closure residual exceeded its bound",
    STATUS["no_memory"]: "out of memory",
    STATUS["bad_option"]: "invalid run options",
}
PROJECTION_ITERATIONS = 3  # Gauss-Newton from an O(tol) drift: converged after 2

_P = C.VOIDP
_run = C.declare("rpr_run", C.LONG, _P, _P, _P)
_run_workspace = C.declare("rpr_run_workspace", C.LONG, _P, _P)
_run_memory = C.declare("rpr_run_memory", C.LONG, _P, _P)
STATS = C.STATS  # the kernel's counters by name: accepted, rejected, evaluations, ...


def options(rtol: float, atol: float, max_residual: float, max_steps: int,
            method: str = "dop853") -> C.RunOptions:
    """The kernel's run options; method is a name of _clib.METHODS."""
    if method not in C.METHODS:
        raise ValueError(f"unknown integration method {method!r}; one of "
                         f"{', '.join(C.METHODS)}")
    return C.RunOptions(method=C.METHODS[method], rtol=float(rtol), atol=float(atol),
                        max_residual=float(max_residual), max_steps=int(max_steps),
                        projection_iterations=PROJECTION_ITERATIONS)


def new_memory(packed: Packed, opts: C.RunOptions) -> np.ndarray:
    """The zeroed memory the method carries between calls (empty for DOP853)."""
    size = int(_run_memory(packed.address, ctypes.addressof(opts)))
    if size < 0:
        raise ValueError(f"run options {opts.method} unknown to the kernel")
    return np.zeros(size)


class Grid:
    """The buffers of one rpr_run over `count` output times and its rpr_run_io struct, which
    points into them: made (and checked) once, so a run is one C call on three addresses.

    Fill t (count), drives (count, 3, 3: rows pos, vel, acc of rho_d, theta_d, phi_p at
    t[k]) and y (the consistent state at t[0]), then `run`. memory: the method's
    (new_memory), kept by the caller across Grids."""

    def __init__(self, packed: Packed, opts: C.RunOptions, count: int, memory: np.ndarray):
        lay = packed.layout
        size = 2 * lay.size
        self.y, self.t, self.drives = np.zeros(size), np.zeros(count), np.zeros((count, 3, 3))
        self.out_y = np.zeros((count, size))
        self.out_lam = np.zeros((count, lay.constraints))
        self.out_res = np.zeros(count)
        self._keep = (packed, opts, memory)  # the struct addresses below point into them
        ws = int(_run_workspace(packed.address, ctypes.addressof(opts)))
        if ws < 0:
            raise ValueError(f"run options {opts.method} or actuation "
                             f"{packed.struct.actuation} unknown to the kernel")
        self.workspace = np.zeros(ws)
        self.io = C.RunIO(y=C.addr(self.y), t_grid=C.addr(self.t), n_grid=count,
                          drives=C.addr(self.drives), out_y=C.addr(self.out_y),
                          out_lam=C.addr(self.out_lam), out_res=C.addr(self.out_res),
                          workspace=C.addr(self.workspace), workspace_size=ws,
                          memory=C.addr(memory) if memory.size else None,
                          memory_size=memory.size)
        self._args = (packed.address, ctypes.addressof(opts), ctypes.addressof(self.io))

    def run(self, h: float) -> int:
        """Integrate from t[0] through every t[k], starting with step h. Fills out_y[k],
        out_lam[k], out_res[k] for k >= 1 (row 0 is the caller's), leaves y at the last state
        reached and in io: k (last completed grid index), h (the step to continue with),
        stats (indexed by STATS), stroke_chain. Returns the status (STATUS)."""
        self.io.h = h
        return _run(*self._args)


def state_derivative(packed: Packed, y, t, drv, lam):
    """[qd, q''] at one state (allocating); fills the multipliers lam."""
    ydot = np.empty(np.size(y))
    accelerations(packed, y, t, drv, ydot, lam, np.empty(workspace_size(packed)))
    return ydot
