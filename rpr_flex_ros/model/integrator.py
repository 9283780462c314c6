"""Adaptive DOP853 over a grid of output times, with projection onto the constraints.

One compiled call integrates any number of output intervals [t_k, t_k+1]; the moving
constraints are given as samples (pos, vel, acc) at the grid times and interpolated by a
quintic per interval that matches them at both ends (so the drive is C2). The batch API passes the whole grid, the stepping API one interval at a
time, carrying the step size: both give bit-identical results on the same grid.

Step-size control and error norm follow scipy.integrate.DOP853 (Hairer's 5th/3rd-order
combined estimate). After each accepted step the state is projected onto Phi = 0 and
Phi_q qd = v_drive (drift control), so the closure residual stays at rounding level.
"""
from __future__ import annotations

import numpy as np

from . import _dop853_tableau as tab
from .dynamics import (_jit, accelerations, closure_residual, drive_eval, hermite, project,
                       size_of, workspace_size)

OK, SINGULAR, STEP_UNDERFLOW, TOO_MANY_STEPS, STROKE, DRIFT = range(6)
STATUS_TEXT = {
    SINGULAR: "the KKT system became singular or the state non-finite",
    STEP_UNDERFLOW: "the step size fell below its floor",
    TOO_MANY_STEPS: "the step budget of the interval was exhausted",
    STROKE: "a chain left its stroke 0 <= rho_i <= l",
    DRIFT: "the closure residual exceeded its bound",
}
_A, _B, _C, _E3, _E5 = tab.A, tab.B, tab.C, tab.E3, tab.E5
_S = tab.N_STAGES
_PROJECTION_ITERATIONS = 3  # Gauss-Newton from an O(tol) drift: converged after 2


@_jit
def _finite(v):
    for x in v:
        if not np.isfinite(x):
            return False
    return True


@_jit
def _combine(out, base, h, weights, K, count):
    """out = base + h * sum_j weights[j] K[j] over j < count (contiguous inner loop)."""
    out[:] = base
    for j in range(count):
        w = h * weights[j]
        if w != 0.0:
            row = K[j]
            for i in range(out.shape[0]):
                out[i] += w * row[i]


@_jit
def run(y, h, t_grid, drives, ipar, fpar, chains, modal, rtol, atol, max_residual,
        max_steps, out_y, out_lam, out_res, stats):
    """Integrate from t_grid[0] (state y, consistent) through every t_grid[k].

    drives[k] (3, 3): rows pos, vel, acc of (rho_d, theta_d, phi_p) at t_grid[k].
    Fills out_y[k], out_lam[k], out_res[k] for k = 1..K (row 0 = the start).
    stats: [accepted steps, rejected steps, rhs evaluations, offending chain].
    Returns (status, last completed grid index, step size to continue with)."""
    N, mc = size_of(ipar)
    n = ipar[0]
    S2 = 2 * N
    l = fpar[0]
    K = np.empty((_S + 1, S2))
    ydot = np.empty(S2)
    lam = np.empty(mc)
    ystage = np.empty(S2)
    ynew = np.empty(S2)
    err5 = np.empty(S2)
    err3 = np.empty(S2)
    zero = np.zeros(S2)
    drv = np.empty((3, 3))
    dc = np.empty((3, 6))
    ws = np.empty(workspace_size(ipar))
    h_min = 1e-14 * max(1.0, abs(t_grid[-1]))
    for k in range(t_grid.shape[0] - 1):
        t0, t1 = t_grid[k], t_grid[k + 1]
        hermite(t1 - t0, drives[k], drives[k + 1], dc)
        tau = 0.0
        span = t1 - t0
        drive_eval(dc, 0.0, drv)
        if not accelerations(y, t0, drv, ipar, fpar, chains, modal, ydot, lam, ws):
            return SINGULAR, k, h
        K[0, :] = ydot
        steps = 0
        while tau < span:
            if steps >= max_steps:
                return TOO_MANY_STEPS, k, h
            steps += 1
            h_free = h
            if tau + h >= span or span - (tau + h) < 1e-3 * h:
                h = span - tau
            clamped = h < h_free
            ok = True
            for s in range(1, _S):
                _combine(ystage, y, h, _A[s], K, s)
                drive_eval(dc, tau + _C[s] * h, drv)
                ok &= accelerations(ystage, t0 + tau + _C[s] * h, drv, ipar, fpar, chains, modal,
                                    K[s], lam, ws)
            _combine(ynew, y, h, _B, K, _S)
            drive_eval(dc, tau + h, drv)
            ok &= accelerations(ynew, t0 + tau + h, drv, ipar, fpar, chains, modal, K[_S], lam, ws)
            stats[2] += _S
            _combine(err5, zero, 1.0, _E5, K, _S + 1)
            _combine(err3, zero, 1.0, _E3, K, _S + 1)
            e5 = 0.0
            e3 = 0.0
            for i in range(S2):
                sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
                e5 += (err5[i] / sc) ** 2
                e3 += (err3[i] / sc) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h * e5 / np.sqrt((e5 + 0.01 * e3) * S2)
            if not ok or not np.isfinite(err):
                stats[1] += 1
                h = 0.2 * h
                if h < h_min:
                    return SINGULAR, k, h
                continue
            if err < 1.0:
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** (-1.0 / 8.0))
                tau = span if clamped or tau + h >= span else tau + h
                y[:] = ynew
                drive_eval(dc, tau, drv)
                project(y, drv, ipar, fpar, chains, modal, _PROJECTION_ITERATIONS)
                if not accelerations(y, t0 + tau, drv, ipar, fpar, chains, modal, ydot, lam, ws):
                    return SINGULAR, k, h
                K[0, :] = ydot
                stats[0] += 1
                stats[2] += 1
                h = h_free if clamped else h * factor
            else:
                stats[1] += 1
                h = h * max(0.2, 0.9 * err ** (-1.0 / 8.0))
                if h < h_min:
                    return STEP_UNDERFLOW, k, h
        # interval done: y is at t1, ydot/lam evaluated there
        drive_eval(dc, span, drv)
        res = closure_residual(y, drv, ipar, fpar, chains, modal)
        out_y[k + 1, :] = y
        out_lam[k + 1, :] = lam
        out_res[k + 1] = res
        if not _finite(y) or not _finite(lam):
            return SINGULAR, k, h
        if res > max_residual:
            return DRIFT, k, h
        for i in range(n):
            if y[i] < 0.0 or y[i] > l:
                stats[3] = i
                return STROKE, k, h
    return OK, t_grid.shape[0] - 1, h


@_jit
def state_derivative(y, t, drv, ipar, fpar, chains, modal, lam):
    """[qd, q''] at one state (allocating); fills the multipliers lam."""
    N, _ = size_of(ipar)
    ydot = np.empty(2 * N)
    accelerations(y, t, drv, ipar, fpar, chains, modal, ydot, lam, np.empty(workspace_size(ipar)))
    return ydot
