"""Control laws for effort actuation, the plugins pd and tip (control.plugin), with their
gains (units and ranges in the metadata).

A law sees what the simulator publishes: the joints of /rpr/joint_states (positions and
rates of rho_i, theta_i, phi_p) and, for the vibration-aware law, the link tip deflections
w_i(l) and their rates of /rpr/tip_deflection. It returns the efforts of the actuated joints
(order m.actuated), N for rho_i, N m for theta_i and phi_p.

(a) PD: the baseline an engineer tunes on the rigid model,
        u = u_ff(t) + Kp (q*(t) - q) + Kd (q*'(t) - q'),
    q* the rigid inverse kinematics of the reference, u_ff the rigid inverse dynamics.
(b) Tip feedback (law "tip"): the same gains, but the errors are taken at the platform as
    the flexible links really carry it, measured through the flexible forward kinematics of
    the driven chain (its joints and its tip deflection w_d(l), w_d'), and mapped to the
    actuated joints by the rigid Jacobian J (q_a' = J p'):
        u = u_ff + Kp ((1 - alpha) (q* - q) + alpha J (p* - p_hat))
                 + Kd ((1 - beta) (q*' - q') + beta J (p*' - p_hat')).
    alpha = beta = 0 is law (a). alpha = 1 corrects the links' deflection (the joints move so
    that the tip, not the rigid image of the joints, follows the reference); beta injects
    damping on the tip rate, which the joint rates do not see. alpha = 1 with beta = 1 tracks
    better still but excites the links (peak effort +60 % on the 3-RPR), so beta = 0.5.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.kinematics import platform_position
from ..schema import field
from .plugin import JOINTS, TIPS, Description, Plugin, State
from .reference import Table


@dataclass(frozen=True)
class PdGains:
    """Gains per joint kind (the rigid 3-RPR tuned: about 30 Hz joint loops)."""
    kp_rho: float = field("N/m", "position gain of rho_i", 0.0, 1e7, default=2.0e4)
    kd_rho: float = field("N s/m", "rate gain of rho_i", 0.0, 1e5, default=2.0e2)
    kp_theta: float = field("N m/rad", "position gain of theta_i", 0.0, 1e6, default=2.0e2)
    kd_theta: float = field("N m s/rad", "rate gain of theta_i", 0.0, 1e4, default=2.0)
    kp_phi: float = field("N m/rad", "position gain of phi_p", 0.0, 1e6, default=2.0e1)
    kd_phi: float = field("N m s/rad", "rate gain of phi_p", 0.0, 1e4, default=0.2)


@dataclass(frozen=True)
class TipGains(PdGains):
    """Law pd's gains and the shares of the errors measured at the platform."""
    alpha: float = field("-", "share of the position error measured at the platform", 0.0,
                        1.0, default=1.0)
    beta: float = field("-", "share of the rate error measured at the platform", 0.0, 1.0,
                       default=0.5)


def platform_pose(m, state: State) -> np.ndarray:
    """(x_p, y_p, phi_p) from the driven chain's joints and tip deflection (closure)."""
    n, d = m.n, m.driven_chain - 1
    q, w = state.joints.position, state.tips.position
    return np.array([*platform_position(m, q[d], q[n + d], q[2 * n], w[d]), q[2 * n]])


def platform_rate(m, state: State) -> np.ndarray:
    """(x_p', y_p', phi_p') from the driven chain's joints and tip deflection: the platform
    P = A_d + (rho_d + l) e(theta_d) + w_d n(theta_d) - r_PC e(phi_d + phi_p), differentiated."""
    n, d = m.n, m.driven_chain - 1
    q, qd = state.joints.position, state.joints.velocity
    rho, th, php = q[d], q[n + d], q[2 * n]
    rhod, thd, phpd = qd[d], qd[n + d], qd[2 * n]
    w, wd = state.tips.position[d], state.tips.velocity[d]
    L, r = rho + m.link.length, m.platform.attachment_radius
    c, s = math.cos(th), math.sin(th)  # e = (c, s), its normal (-s, c): plain floats (3 us)
    ang = m.chains[d].attachment_angle + php
    along, across, spin = rhod - w * thd, L * thd + wd, r * phpd
    return np.array([along * c + across * -s + spin * math.sin(ang),
                     along * s + across * c + spin * -math.cos(ang), phpd])


class Pd(Plugin):
    """Law (a) 'pd': PD on the actuated joints about the rigid inverse kinematics of the
    reference, plus the rigid inverse dynamics as feedforward. The reference terms come
    from a Table, a block of samples at a time (the same numbers as computed per sample)."""

    reads = frozenset({JOINTS})
    Gains = PdGains
    platform = False  # whether the Table carries the platform terms (law tip)

    def configure(self, description: Description, gains) -> None:
        """Once, before the first update: the actuated joints' slots and gains per kind, the
        reference table."""
        super().configure(description, gains)
        m = description.manipulator
        order = description.joints
        self.slot = np.array([order.index(name) for name in description.actuated])
        self.retune(gains)
        self.table = Table(m, description.rate, platform=self.platform, plan=description.plan)

    def retune(self, gains) -> None:
        """The gain of each actuated joint, by its kind (rho, theta, phi)."""
        super().retune(gains)
        kinds = [name.split("_")[0] for name in self.description.actuated]
        table = {"rho": (gains.kp_rho, gains.kd_rho), "theta": (gains.kp_theta, gains.kd_theta),
                 "phi": (gains.kp_phi, gains.kd_phi)}
        self.kp = np.array([table[k][0] for k in kinds])
        self.kd = np.array([table[k][1] for k in kinds])

    def follow(self, plan) -> None:
        """Track plan from now on: the table drops the terms of the former plan."""
        super().follow(plan)
        self.table.plan = plan  # drops the terms computed along the former plan

    def update(self, t: float, state: State) -> np.ndarray:
        """The efforts (description.actuated order) to hold over [t, t + period]."""
        ref, k = self.table.at(t)
        error = ref.pos[k] - state.joints.position[self.slot]
        rate_error = ref.vel[k] - state.joints.velocity[self.slot]
        error, rate_error = self.errors(ref, k, state, error, rate_error)
        return ref.feedforward[k] + self.kp * error + self.kd * rate_error

    def errors(self, ref, k: int, state: State, error, rate_error):
        """The position and rate errors the gains act on: law pd's are the joints'."""
        return error, rate_error


class Tip(Pd):
    """Law (b) 'tip': law pd's gains on errors measured at the platform through the driven
    chain's tip deflection, mapped to the joints by the rigid Jacobian (alpha, beta)."""

    reads = frozenset({JOINTS, TIPS})
    Gains = TipGains
    platform = True

    def errors(self, ref, k: int, state: State, error, rate_error):
        """Law tip's errors: shares alpha, beta of them measured at the platform."""
        g, jac, m = self.gains, ref.jacobian[k], self.description.manipulator
        error = (1.0 - g.alpha) * error + g.alpha * jac @ (ref.pose[k] - platform_pose(m, state))
        rate_error = ((1.0 - g.beta) * rate_error
                      + g.beta * jac @ (ref.rate[k] - platform_rate(m, state)))
        return error, rate_error
