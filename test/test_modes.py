"""Mode shapes (Eqs 8-10) and the modal integrals."""
import math

import mpmath
import numpy as np
import pytest
from scipy.optimize import brentq

from rpr_flex_ros.model import modes

EQ10 = ["1.875104069", "4.694091133", "7.854757438", "10.99554073"]


@pytest.mark.parametrize("j, printed", list(enumerate(EQ10, start=1)))
def test_alpha_matches_eq10_to_its_printed_digits(j, printed):
    # Eq (10) prints alpha_1..3 with 9 decimals and alpha_4 with 8: the root must round to
    # the printed value, i.e. lie within half a unit of its last digit (5e-10, resp. 5e-9).
    half_unit = 0.5 * 10.0 ** -len(printed.split(".")[1])
    assert abs(modes.alpha_root(j) - float(printed)) <= half_unit


@pytest.mark.parametrize("j", range(1, 7))
def test_alpha_solves_eq9_like_brentq(j):
    # Independent root finder on the bounded form of Eq (9), to rounding (1e-12).
    ref = brentq(modes.frequency_equation, (j - 1) * math.pi + 1e-9, j * math.pi, xtol=1e-15)
    assert modes.alpha_root(j) == pytest.approx(ref, abs=1e-12)


def test_orthonormality_and_stiffness_integrals():
    mi = modes.modal_integrals(6)
    # Eq (8) normalised: int psi_j psi_k = delta_jk; int psi_j'' psi_k'' = alpha_j^4 delta_jk.
    assert np.abs(mi.mass - np.eye(6)).max() < 1e-12
    assert np.abs(mi.stiffness / mi.alpha[:, None] ** 4 - np.eye(6)).max() < 1e-12
    # classical closed forms: psi_j(1) = 2 (-1)^j, int psi_j = -2 sigma_j / alpha_j
    a = mi.alpha
    sigma = (np.cos(a) + np.cosh(a)) / (np.sin(a) + np.sinh(a))
    np.testing.assert_allclose(mi.tip, 2.0 * (-1.0) ** np.arange(1, 7), atol=1e-12)
    np.testing.assert_allclose(mi.mean, -2.0 * sigma / a, atol=1e-13)


def test_psi_has_no_cancellation_up_to_mode_6():
    # Reference: Eq (8) evaluated in 50-digit arithmetic. The textbook double-precision form
    # loses ~7 digits at alpha_6 (cosh ~ 1e7); the stable form must keep ~1e-13.
    mpmath.mp.dps = 50
    xi = np.linspace(0.0, 1.0, 41)
    a = modes.alphas(6)
    for j in range(6):
        aj = mpmath.findroot(lambda x: mpmath.cos(x) * mpmath.cosh(x) + 1, a[j])
        sig = (mpmath.cos(aj) + mpmath.cosh(aj)) / (mpmath.sin(aj) + mpmath.sinh(aj))
        ref = [float((mpmath.cos(aj * x) - mpmath.cosh(aj * x))
                     - sig * (mpmath.sin(aj * x) - mpmath.sinh(aj * x))) for x in xi]
        assert np.abs(modes.psi(a, xi)[j] - ref).max() < 1e-12


def test_derivatives_are_consistent():
    # psi'' against a central difference of psi' (h = 1e-5: truncation ~1e-10 * alpha^4).
    a, xi, h = modes.alphas(4), np.linspace(0.05, 0.95, 7), 1e-5
    fd = (modes.psi(a, xi + h, 1) - modes.psi(a, xi - h, 1)) / (2 * h)
    np.testing.assert_allclose(modes.psi(a, xi, 2), fd, rtol=1e-7, atol=1e-6)
    # clamped end: psi(0) = psi'(0) = 0; free end: psi''(1) = psi'''(1) = 0
    assert np.abs(modes.psi(a, 0.0)).max() < 1e-14 and np.abs(modes.psi(a, 0.0, 1)).max() < 1e-13
    assert np.abs(modes.psi(a, 1.0, 2)).max() < 1e-9 and np.abs(modes.psi(a, 1.0, 3)).max() < 1e-8
