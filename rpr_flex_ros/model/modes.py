"""Clamped-free Euler-Bernoulli mode shapes (Eqs 8-9) and the modal integrals of the model.

psi_j(xi) = (cos a xi - cosh a xi) - sigma (sin a xi - sinh a xi), sigma = (cos a + cosh a) /
(sin a + sinh a). Written with exponentials, the hyperbolic part becomes
0.5 (sigma - 1) e^{a xi} - 0.5 (sigma + 1) e^{-a xi} with sigma - 1 = (cos a - sin a + e^-a) /
(sin a + sinh a), which has no cancellation, so psi_j stays accurate for j up to 6 and beyond
(the textbook form loses about log10(cosh a_6) = 7 digits).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

_QUAD_POINTS = 64  # Gauss-Legendre points: exact to rounding for these entire functions, r <= 6


def frequency_equation(alpha: float) -> float:
    """Eq (9) divided by cosh(alpha): cos(alpha) + 1/cosh(alpha), same roots, bounded."""
    return math.cos(alpha) + 1.0 / math.cosh(alpha)


def alpha_root(j: int) -> float:
    """j-th root of cos(a) cosh(a) + 1 = 0: safeguarded Newton in ((j-1) pi, j pi), where
    cos(a) + 1/cosh(a) changes sign exactly once."""
    lo, hi = (j - 1) * math.pi, j * math.pi
    flo = frequency_equation(lo)
    x = 0.5 * (lo + hi)
    for _ in range(200):
        f = frequency_equation(x)
        if f == 0.0:
            return x
        if (f < 0) == (flo < 0):
            lo, flo = x, f
        else:
            hi = x
        df = -math.sin(x) - math.tanh(x) / math.cosh(x)
        step = x - f / df if df != 0.0 else lo
        x = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo < 4e-16 * hi:
            break
    return x


def alphas(r: int) -> np.ndarray:
    """The first r roots alpha_j of the cantilever's frequency equation, Eq (9)."""
    return np.array([alpha_root(j) for j in range(1, r + 1)])


def _sigma_terms(alpha: np.ndarray):
    s = np.sin(alpha) + np.sinh(alpha)
    sigma = (np.cos(alpha) + np.cosh(alpha)) / s
    sigma_m1 = (np.cos(alpha) - np.sin(alpha) + np.exp(-alpha)) / s
    return sigma, sigma_m1


def psi(alpha: np.ndarray, xi, derivative: int = 0) -> np.ndarray:
    """psi_j^(k)(xi) d/dxi, shape (r, len(xi)); derivative k in 0..3."""
    alpha = np.atleast_1d(np.asarray(alpha, float))[:, None]
    xi = np.atleast_1d(np.asarray(xi, float))[None, :]
    sigma, sigma_m1 = (t[:, None] for t in _sigma_terms(alpha[:, 0]))
    ax = alpha * xi
    # derivatives of (cos, sin) cycle; of e^{+-a xi} multiply by (+-a)^k
    trig = [(np.cos(ax), np.sin(ax)), (-np.sin(ax), np.cos(ax)),
            (-np.cos(ax), -np.sin(ax)), (np.sin(ax), -np.cos(ax))][derivative]
    k = derivative
    value = (trig[0] - sigma * trig[1]
             + 0.5 * sigma_m1 * np.exp(ax)
             - 0.5 * (sigma + 1.0) * (-1.0) ** k * np.exp(-ax))
    return alpha ** k * value


@dataclass(frozen=True)
class ModalIntegrals:
    """Everything the equations need from the mode shapes of one link (dimensionless)."""
    alpha: np.ndarray   # roots of Eq (9)
    tip: np.ndarray     # psi_j(1)
    mean: np.ndarray    # a_j = int_0^1 psi_j dxi
    moment: np.ndarray  # b_j = int_0^1 xi psi_j dxi
    mass: np.ndarray    # M_hat_jk = int psi_j psi_k (identity: orthonormal modes)
    stiffness: np.ndarray  # K_hat_jk = int psi_j'' psi_k'' (diag alpha_j^4)


@functools.lru_cache(maxsize=None)
def modal_integrals(r: int) -> ModalIntegrals:
    """Cached per r (the arrays are shared: treat them as read-only)."""
    a = alphas(r)
    nodes, weights = np.polynomial.legendre.leggauss(_QUAD_POINTS)
    xi, w = 0.5 * (nodes + 1.0), 0.5 * weights
    p0, p2 = psi(a, xi), psi(a, xi, 2)
    return ModalIntegrals(
        alpha=a,
        tip=psi(a, 1.0)[:, 0],
        mean=p0 @ w,
        moment=p0 @ (w * xi),
        mass=(p0 * w) @ p0.T,
        stiffness=(p2 * w) @ p2.T,
    )
