"""The equations of motion against Lagrange's equations derived symbolically from T and V.

The link kinetic energy of Eq (12) (optionally with the axial term -w theta_dot) is expanded
in x and the mode shapes, integrated term by term with the modal integrals, and sympy
differentiates the Lagrangian. M(q) and Q(q, qd, t) of the compiled kernels must match.
"""
import functools

import numpy as np
import pytest
import sympy as sp

from rpr_flex_ros.model import dynamics, params
from rpr_flex_ros.model.dynamics import Packed
from rpr_flex_ros.model.modes import modal_integrals


@functools.lru_cache(maxsize=None)
def lagrange(n: int, r: int, kappa: int):
    """Symbolic M = d2T/dqd2 and Q = dT/dq - (d2T/dqd dq) qd - dV/dq - dD/dqd + F_e."""
    rho, th = sp.symbols(f"rho1:{n + 1}"), sp.symbols(f"th1:{n + 1}")
    xp, yp, php = sp.symbols("xp yp php")
    eta = [sp.symbols(f"eta{i}_1:{r + 1}") for i in range(1, n + 1)]
    q = [*rho, *th, xp, yp, php, *[e for row in eta for e in row]]
    qd = sp.symbols(f"v0:{len(q)}")
    vel = dict(zip(q, qd))
    m, l, ic, mp, ip = sp.symbols("m l I_c m_p I_p", positive=True)
    a, b = sp.symbols(f"a1:{r + 1}"), sp.symbols(f"b1:{r + 1}")
    k, c = sp.symbols(f"k1:{r + 1}"), sp.symbols(f"c1:{r + 1}")
    fx, fy, tz = sp.symbols("F_x F_y T_z")
    x, P = sp.Symbol("x"), sp.symbols(f"P1:{r + 1}")  # P_j stands for psi_j(x / l)
    rho_a = m / l

    def integrate(expr):
        """int_0^l over x with int psi_j = l a_j, int x psi_j = l^2 b_j, int psi_j psi_k =
        l delta_jk (orthonormal modes)."""
        poly = sp.Poly(sp.expand(expr), x, *P)
        total = 0
        for powers, coeff in poly.terms():
            px, pp = powers[0], powers[1:]
            idx = [j for j, p in enumerate(pp) for _ in range(p)]
            if not idx:
                total += coeff * l ** (px + 1) / (px + 1)
            elif len(idx) == 1 and px <= 1:
                total += coeff * (l * a[idx[0]] if px == 0 else l ** 2 * b[idx[0]])
            elif len(idx) == 2 and px == 0:
                total += coeff * (l if idx[0] == idx[1] else 0)
            else:
                raise AssertionError(f"unexpected monomial {powers}")
        return total

    T = 0
    for i in range(n):
        w = sum(eta[i][j] * P[j] for j in range(r))
        wd = sum(vel[eta[i][j]] * P[j] for j in range(r))
        axial = vel[rho[i]] - kappa * w * vel[th[i]]
        T += sp.Rational(1, 2) * ic * vel[th[i]] ** 2
        T += integrate(sp.Rational(1, 2) * rho_a * (axial ** 2 + ((x + rho[i]) * vel[th[i]] + wd) ** 2))
    T += sp.Rational(1, 2) * mp * (vel[xp] ** 2 + vel[yp] ** 2) + sp.Rational(1, 2) * ip * vel[php] ** 2
    V = sp.Rational(1, 2) * sum(k[j] * eta[i][j] ** 2 for i in range(n) for j in range(r))
    D = sp.Rational(1, 2) * sum(c[j] * vel[eta[i][j]] ** 2 for i in range(n) for j in range(r))
    work = {xp: fx, yp: fy, php: tz}
    M = sp.Matrix([[sp.diff(T, u, v) for v in qd] for u in qd])
    Q = sp.Matrix([sp.diff(T, qi) - sum(sp.diff(T, ui, qj) * uj for qj, uj in zip(q, qd))
                   - sp.diff(V, qi) - sp.diff(D, ui) + work.get(qi, 0) for qi, ui in zip(q, qd)])
    syms = [*q, *qd, m, l, ic, mp, ip, *a, *b, *k, *c, fx, fy, tz]
    return sp.lambdify(syms, M, "numpy"), sp.lambdify(syms, Q, "numpy")


@pytest.mark.parametrize("name, kappa", [("2rpr", 0), ("2rpr", 1), ("1rpr", 1)])
def test_mass_and_forces_match_lagrange(name, kappa):
    m = params.load(name, {"model.axial_velocity_term": bool(kappa), "model.damping_ratio": 0.05,
                           "load.force": [1.5, -2.0], "load.torque": 0.3})
    p, mi = Packed(m), modal_integrals(m.r)
    M_fun, Q_fun = lagrange(m.n, m.r, kappa)
    rng = np.random.default_rng(7)
    size = p.layout.size
    for _ in range(5):
        q = rng.normal(0, 0.3, size)
        q[p.layout.flexible] *= 0.02  # eta ~ mm
        qd = rng.normal(0, 2.0, size)
        mass, force = np.zeros((size, size)), np.empty(size)
        dynamics.mass_and_forces(p, q, qd, 0.0, mass, force)
        s = p.struct
        args = [*q, *qd, s.mass, s.length, s.cylinder_inertia, s.platform_mass,
                s.platform_inertia, *mi.mean, *mi.moment, *p.stiffness, *p.damping, *s.load]
        np.testing.assert_allclose(mass, np.array(M_fun(*args), float), rtol=1e-12, atol=1e-15)
        # forces: rounding of terms up to ~ k eta ~ 1e3 N
        np.testing.assert_allclose(force, np.array(Q_fun(*args), float).ravel(), rtol=1e-10,
                                   atol=1e-9)


def test_gamma_is_the_velocity_part_of_the_constraint_acceleration():
    # Phi_q q'' = gamma means gamma = -d(Phi_q)/dt qd - (drive part): compare the closure rows
    # with a central difference of Phi_q along qd (h = 1e-6: truncation ~1e-12 relative).
    m = params.load("3rpr")
    p = Packed(m)
    rng = np.random.default_rng(3)
    size, mc = p.layout.size, p.layout.constraints
    q, qd = rng.normal(0, 0.3, size), rng.normal(0, 1.0, size)
    drv = np.zeros((3, 3))
    out = np.empty(mc)
    dynamics.gamma(p, q, qd, drv, out)

    def jac(qq):
        phi, j = np.empty(mc), np.empty((mc, size))
        dynamics.constraints(p, qq, drv, phi, j)
        return j
    h = 1e-6
    fd = -((jac(q + h * qd) - jac(q - h * qd)) / (2 * h)) @ qd
    np.testing.assert_allclose(out[:6], fd[:6], rtol=1e-7, atol=1e-8)


def test_schur_accelerations_solve_the_kkt_system():
    # The O(N) arrow-matrix solve and the Schur complement against a dense KKT solve.
    m = params.load("3rpr", {"model.axial_velocity_term": True})
    p = Packed(m)
    rng = np.random.default_rng(5)
    size, mc = p.layout.size, p.layout.constraints
    y = np.concatenate([rng.normal(0, 0.3, size), rng.normal(0, 1.0, size)])
    y[p.layout.flexible] *= 0.01
    drv = rng.normal(0, 1, (3, 3))
    ydot, lam = np.empty(2 * size), np.empty(mc)
    ws = np.empty(dynamics.workspace_size(p))
    assert dynamics.accelerations(p, y, 0.01, drv, ydot, lam, ws)
    mass, force = np.zeros((size, size)), np.empty(size)
    dynamics.mass_and_forces(p, y[:size], y[size:], 0.01, mass, force)
    phi, jac, gam = np.empty(mc), np.empty((mc, size)), np.empty(mc)
    dynamics.constraints(p, y[:size], drv, phi, jac)
    dynamics.gamma(p, y[:size], y[size:], drv, gam)
    kkt = np.block([[mass, -jac.T], [jac, np.zeros((mc, mc))]])
    ref = np.linalg.solve(kkt, np.concatenate([force, gam]))
    np.testing.assert_allclose(ydot[size:], ref[:size], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lam, ref[size:], rtol=1e-9, atol=1e-9)
