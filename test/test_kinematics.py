"""Closure, inverse kinematics, the reference trajectory and the workspace (Eqs 1-5, 17-25)."""
import math

import numpy as np
import pytest

from rpr_flex_ros.errors import ParameterError, WorkspaceError
from rpr_flex_ros.model import kinematics as kin
from rpr_flex_ros.model import params, trajectory
from rpr_flex_ros.model.dynamics import Packed, constraints
from rpr_flex_ros.model.layout import Layout


def test_workspace_radii_of_eqs_3_to_5():
    radii = kin.geometric_radii(params.load("3rpr"))
    # printed in the paper to 3 decimals (mm)
    assert radii["R1"] * 1e3 == pytest.approx(257.735, abs=5e-4)
    assert radii["R2"] * 1e3 == pytest.approx(457.735, abs=5e-4)
    assert radii["R3"] * 1e3 == pytest.approx(142.265, abs=5e-4)


def _closure(m, x, drive):
    p = Packed(m)
    mc = p.layout.constraints
    phi, jac = np.empty(mc), np.empty((mc, x.size))
    constraints(p, x, np.array(drive, float), phi, jac)
    return phi


def test_coordinates_from_modes_close_every_chain(any_manipulator):
    # The closed-form rigid coordinates for a deflected state satisfy Eqs (18)-(19) and the
    # moving constraints to rounding (1e-15 m on 0.3 m lengths).
    m = any_manipulator
    drive = trajectory.driving(m, 0.013)
    eta = np.random.default_rng(1).normal(0, 2e-3, (m.n, m.r))
    x = kin.coordinates_from_modes(m, drive[0], eta)
    assert np.abs(_closure(m, x, drive)).max() < 1e-15


def test_driving_rates_are_the_derivatives_of_the_positions():
    # Closed-form rates of Eqs (23)-(25) against central differences (h = 1e-6 s: the
    # truncation error ~ h^2 * (2 pi f)^3 * R ~ 1e-8 relative).
    m, t, h = params.load("3rpr"), np.linspace(0, 0.1, 11), 1e-6
    pos, vel, acc = trajectory.driving(m, t)
    pp, pm = trajectory.driving(m, t + h), trajectory.driving(m, t - h)
    np.testing.assert_allclose(vel, (pp[0] - pm[0]) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(acc, (pp[1] - pm[1]) / (2 * h), rtol=1e-6, atol=1e-6)


def test_rigid_ik_reaches_the_reference():
    # rigid forward kinematics of chain 1 from (rho_1, theta_1, phi_p) returns P_des (Eq 23-24)
    m = params.load("1rpr")
    t = np.linspace(0, 0.1, 7)
    (rho, th, php), ref = trajectory.driving(m, t)[0].T, trajectory.reference(m, t).pos
    np.testing.assert_allclose(np.array(kin.platform_position(m, rho, th, php)), ref[:, :2].T,
                               atol=1e-15)


def test_the_layout_names_and_finds_every_joint(any_manipulator):
    # X from the closure of a deflected state: the named joints are the drive, the other
    # chains' strokes and phi_p at 2n+2; eta_i_j follow link by link.
    m = any_manipulator
    lay, drive = Layout(m.n, m.r), trajectory.driving(m, 0.013)[0]
    eta = np.arange(1, m.n * m.r + 1).reshape(m.n, m.r) * 1e-4
    x = kin.coordinates_from_modes(m, drive, eta)
    q = dict(zip(lay.joint_names, x[list(lay.joints)]))
    d = m.driven_chain
    assert (q[f"rho_{d}"], q[f"theta_{d}"], q["phi_p"]) == tuple(drive)
    assert lay.joints[-1] == 2 * m.n + 2 and len(set(lay.joints)) == 2 * m.n + 1
    modal = dict(zip(lay.modal_names, x[lay.flexible]))
    assert modal[f"eta_{m.n}_{m.r}"] == eta[-1, -1] and modal["eta_1_1"] == eta[0, 0]
    assert lay.joint_indices(m.actuated) == m.actuated_coordinates
    with pytest.raises(ParameterError, match=r"x: unknown joint 'rho_9' \(known: rho_1"):
        lay.joint_indices(["rho_9"], "x")
    with pytest.raises(ParameterError, match="x: joint 'phi_p' is named twice"):
        lay.joint_indices(["phi_p", "phi_p"], "x")


def test_trajectory_outside_the_workspace_names_chain_and_time():
    m = params.load("3rpr", {"trajectory.radius": 0.2})
    with pytest.raises(WorkspaceError, match=r"chain \d needs rho_\d = .* m at t = .* s"):
        trajectory.check_trajectory(m, 0.1)
    trajectory.check_trajectory(params.load("3rpr"), 0.1)  # the paper's circle is inside


def test_single_chain_workspace_is_the_annulus_of_eqs_2_and_5():
    # 1-RPR, all orientations: P is reachable iff R3 <= |P - A_1| <= R2 (the platform turns
    # about C_1). Probe radii just inside/outside each circle over every orientation.
    m = params.load("1rpr")
    radii = kin.geometric_radii(m)
    a1 = np.array(m.chains[0].base_joint)
    phis = np.linspace(-math.pi, math.pi, 721)
    for rad, inside in [(radii["R3"] + 1e-4, True), (radii["R3"] - 1e-4, False),
                        (radii["R2"] - 1e-4, True), (radii["R2"] + 1e-4, False)]:
        for ang in np.linspace(0, 2 * math.pi, 8, endpoint=False):
            p = a1 + rad * np.array([math.cos(ang), math.sin(ang)])
            ok = any(kin.reachable(m, p[None], phi)[0] for phi in phis)
            assert ok == inside, (rad, ang)


def test_sampled_area_at_fixed_orientation():
    # At a fixed phi_p each chain reaches an annulus l <= |P + r_PC e - A_i| <= 2l: for the
    # 1-RPR the area is pi (4 l^2 - l^2) exactly; the grid error is O(perimeter * cell).
    m, res = params.load("1rpr"), 0.002
    xs, ys, exact, _ = kin.workspace_grid(m, 0.3, res)
    area, l = exact.sum() * res ** 2, m.link.length
    assert area == pytest.approx(3 * math.pi * l ** 2, rel=2 * (6 * math.pi * l) * res / (3 * math.pi * l ** 2))


def test_workspaces_nest_as_in_fig_5():
    # Fig 5: W(3-RPR) within W(2-RPR) within W(1-RPR), and the study circle inside all.
    grids = [kin.workspace_grid(params.load(n), math.pi / 4, 0.004, extent=0.8)[2]
             for n in params.MANIPULATORS]
    assert np.all(grids[2] <= grids[1]) and np.all(grids[1] <= grids[0])
    assert grids[2].sum() < grids[1].sum() < grids[0].sum()


def test_deformed_link_ends_at_the_platform_corner():
    m = params.load("3rpr")
    eta = np.random.default_rng(2).normal(0, 3e-3, (3, 3))
    x = kin.coordinates_from_modes(m, trajectory.driving(m, 0.02)[0], eta)
    np.testing.assert_allclose(kin.deformed_links(m, x)[:, -1], kin.platform_corners(m, x),
                               atol=1e-15)
