"""Adaptive integrators over a grid of output times, with projection onto the constraints.

METHODS: "dop853" (explicit, rpr_run in kernel.c) and "radau" (Radau IIA order 5,
implicit, rpr_run_radau in radau5.c). One compiled call integrates any number of output intervals
[t_k, t_k+1]; the moving constraints are given as samples (pos, vel, acc) at the grid times
and interpolated by a quintic per interval that matches them at both ends (so the drive is
C2). The batch API passes the whole grid, the stepping API one interval at a time, carrying
the step size: both give bit-identical results on the same grid.

Step-size control and error norm follow scipy.integrate.DOP853 (Hairer's 5th/3rd-order
combined estimate). After each accepted step the state is projected onto Phi = 0 and
Phi_q qd = v_drive (drift control), so the closure residual stays at rounding level.
Radau's Jacobian, LU factors and step history persist between calls in a caller-owned
buffer (`new_state`), so stepping and batch stay bit-identical for it too.
"""
from __future__ import annotations

import numpy as np

from . import _dop853_tableau as tab
from . import _clib as C
from .dynamics import accelerations, workspace_size

OK, SINGULAR, STEP_UNDERFLOW, TOO_MANY_STEPS, STROKE, DRIFT = range(6)
STATUS_TEXT = {
    SINGULAR: "the KKT system became singular or the state non-finite",
    STEP_UNDERFLOW: "the step size fell below its floor",
    TOO_MANY_STEPS: "the step budget of the interval was exhausted",
    STROKE: "a chain left its stroke 0 <= rho_i <= l",
    DRIFT: "the closure residual exceeded its bound",
}
_S = tab.N_STAGES
if _S != 12 or tab.A.shape != (_S, _S):
    raise ImportError("kernel.c is written for the 12-stage DOP853 tableau")
# the tableau is passed to the C kernel on every call: C-contiguous float64 copies, kept alive
# here, with their addresses looked up once
_A, _B, _C, _E3, _E5 = (np.ascontiguousarray(a, np.float64)
                        for a in (tab.A, tab.B, tab.C, tab.E3, tab.E5))
_TABLEAU = tuple(a.ctypes.data for a in (_A, _B, _C, _E3, _E5))
_PROJECTION_ITERATIONS = 3  # Gauss-Newton from an O(tol) drift: converged after 2

_D, _L = C.DBL, C.LONG
# run is the per-interval call of the stepping API (every millisecond of the simulator node):
# its 16 arrays go as plain addresses (C.addr; ndpointer's own check would cost more than the
# kernel's work on an interval), each one checked by C.arg_in / C.arg_out first, as
# ndpointer would (plus the shape).
_P = C.VOIDP
_run = C.declare("rpr_run", _L, _P, C.DBLP, _P, _L, _P, _P, _P, _P, _P, _D, _D, _D, _L, _L,
                 _P, _P, _P, _P, _P, _P, _P, _P, _P, C.LONGP)
_run_radau = C.declare("rpr_run_radau", _L, _P, C.DBLP, _P, _L, _P, _P, _P, _P, _P, _D, _D,
                       _D, _L, _L, _P, _P, _P, _P, _P, C.LONGP)
_radau_state_size = C.declare("rpr_radau_state_size", _L, C.I64)
METHODS = ("dop853", "radau")
N_STATS = 6  # accepted, rejected, rhs evaluations, offending chain, LU factorisations, Jacobians


def new_state(method, ipar):
    """The zeroed buffer a method carries between calls (empty for DOP853)."""
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    ipar = C.arg_in(ipar, "ipar", shape=(4,), dtype=np.int64)
    return np.zeros(int(_radau_state_size(ipar)) if method == "radau" else 0)


def _arrays(y, t_grid, drives, ipar, fpar, chains, modal, out_y, out_lam, out_res, stats,
            state):
    """The 12 arrays of rpr_run(_radau) in its order, checked (shape, dtype, contiguity)."""
    ipar, fpar, chains, modal, n, r, N, mc = C.params(ipar, fpar, chains, modal)
    t_grid = C.arg_in(t_grid, "t_grid")
    K = t_grid.shape[0]
    if t_grid.ndim != 1 or K < 1:
        raise ValueError(f"t_grid: expected a non-empty vector, got shape {t_grid.shape}")
    return (C.arg_out(y, "y", shape=(2 * N,)), t_grid,
            C.arg_in(drives, "drives", shape=(K, 3, 3)), ipar, fpar, chains, modal,
            C.arg_out(out_y, "out_y", shape=(K, 2 * N)),
            C.arg_out(out_lam, "out_lam", shape=(K, mc)),
            C.arg_out(out_res, "out_res", shape=(K,)),
            C.arg_out(stats, "stats", shape=(N_STATS,), dtype=np.int64),
            C.arg_out(state, "state", shape=(int(_radau_state_size(ipar)),))
            if state.size else state)


def _call(addresses, K, h, rtol, atol, max_residual, max_steps):
    h_io, k_out = C.DBL(float(h)), C.LONG(0)
    y, t_grid, drives, ipar, fpar, chains, modal, out_y, out_lam, out_res, stats, state = \
        addresses
    common = (y, h_io, t_grid, K, drives, ipar, fpar, chains, modal, float(rtol), float(atol),
              float(max_residual), int(max_steps), _PROJECTION_ITERATIONS, out_y, out_lam,
              out_res, stats)
    if state is None:
        status = _run(*common, *_TABLEAU, k_out)
    else:
        status = _run_radau(*common, state, k_out)
    return int(status), int(k_out.value), float(h_io.value)


def _addresses(arrays):
    *rest, state = arrays
    return (*(C.addr(a) for a in rest), C.addr(state) if state.size else None)


def run(y, h, t_grid, drives, ipar, fpar, chains, modal, rtol, atol, max_residual,
        max_steps, out_y, out_lam, out_res, stats, state):
    """Integrate from t_grid[0] (state y, consistent) through every t_grid[k].

    drives[k] (3, 3): rows pos, vel, acc of (rho_d, theta_d, phi_p) at t_grid[k].
    Fills out_y[k], out_lam[k], out_res[k] for k = 1..K (row 0 = the start); y is updated in
    place to the last state reached.
    stats: [accepted steps, rejected steps, rhs evaluations, offending chain, LU
    factorisations, Jacobians]; state: new_state(method) (the method is chosen by its size).
    Returns (status, last completed grid index, step size to continue with)."""
    arrays = _arrays(y, t_grid, drives, ipar, fpar, chains, modal, out_y, out_lam, out_res,
                     stats, state)
    # the arrays (and any checked copies) stay referenced here through the C call
    return _call(_addresses(arrays), len(arrays[1]), h, rtol, atol, max_residual, max_steps)


class Stepper:
    """`run` over one interval at a time into buffers made and checked once: the stepping
    API's per-millisecond call, where checking and converting 11 arrays per call cost about
    a third of the kernel's own work on the 1-RPR. Same kernel call, same numbers."""

    def __init__(self, size, mc, ipar, fpar, chains, modal, rtol, atol, max_residual,
                 max_steps, state):
        arrays = _arrays(np.zeros(size), np.zeros(2), np.zeros((2, 3, 3)), ipar, fpar, chains,
                         modal, np.zeros((2, size)), np.zeros((2, mc)), np.zeros(2),
                         np.zeros(N_STATS, np.int64), state)
        (self.y, self.t, self.drives, *self._params, self.out_y, self.out_lam, self.out_res,
         self.stats, self.state) = arrays  # kept: the addresses below point into them
        self._addresses = _addresses(arrays)
        self._tolerances = (rtol, atol, max_residual, max_steps)

    def step(self, y, h, t0, t1, drive0, drive1):
        """From (t0, y) to t1; results in out_y[1], out_lam[1], out_res[1], stats, and y is
        left in self.y. Returns run's (status, k, h)."""
        self.y[:], self.t[:], self.stats[:] = y, (t0, t1), 0
        self.drives[0], self.drives[1] = drive0, drive1
        return _call(self._addresses, 2, h, *self._tolerances)


def state_derivative(y, t, drv, ipar, fpar, chains, modal, lam):
    """[qd, q''] at one state (allocating); fills the multipliers lam."""
    ydot = np.empty(np.size(y))
    accelerations(y, t, drv, ipar, fpar, chains, modal, ydot, lam,
                  np.empty(workspace_size(ipar)))
    return ydot
