"""Control laws for effort actuation, with their gains (units and ranges in the metadata).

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

from .. import schema
from ..errors import ParameterError
from ..model import params
from ..model.kinematics import tip_deflections
from ..model.params import Manipulator
from ..schema import field
from ..model.trajectory import Plan
from .reference import Table

LAWS = ("pd", "tip")


@dataclass(frozen=True)
class Gains:
    """Gains of both laws, per joint kind (the rigid 3-RPR tuned: about 30 Hz joint loops)."""
    kp_rho: float = field("N/m", "position gain of rho_i", 0.0, 1e7, default=2.0e4)
    kd_rho: float = field("N s/m", "rate gain of rho_i", 0.0, 1e5, default=2.0e2)
    kp_theta: float = field("N m/rad", "position gain of theta_i", 0.0, 1e6, default=2.0e2)
    kd_theta: float = field("N m s/rad", "rate gain of theta_i", 0.0, 1e4, default=2.0)
    kp_phi: float = field("N m/rad", "position gain of phi_p", 0.0, 1e6, default=2.0e1)
    kd_phi: float = field("N m s/rad", "rate gain of phi_p", 0.0, 1e4, default=0.2)
    alpha: float = field("-", "law tip: share of the position error measured at the platform",
                         0.0, 1.0, default=1.0)
    beta: float = field("-", "law tip: share of the rate error measured at the platform",
                        0.0, 1.0, default=0.5)


def gains_from(values: dict) -> Gains:
    """Gains from a {name: value} mapping (YAML, --gain), validated like the manipulator."""
    return schema.build(Gains, dict(values), "gains")


@dataclass(frozen=True)
class Measurement:
    """What the laws read: q, qd of the joints (rho_1..n, theta_1..n, phi_p) and the tip
    deflections w, wd (n) of every link (m, m/s)."""
    q: np.ndarray
    qd: np.ndarray
    w: np.ndarray
    wd: np.ndarray


def measure(m: Manipulator, y: np.ndarray) -> Measurement:
    """The measurement of state y = [X, X']: joints rho_i, theta_i, phi_p and tip deflections."""
    size = len(y) // 2
    joints = list(range(2 * m.n)) + [2 * m.n + 2]
    x, xd = y[:size], y[size:]
    return Measurement(x[joints], xd[joints], tip_deflections(m, x), tip_deflections(m, xd))


def _joint_slot(m: Manipulator, names) -> list[int]:
    """Positions of the named joints in the joint vector (rho.., theta.., phi_p)."""
    order = params.joint_names(m)
    return [order.index(name) for name in names]


def platform_pose(m: Manipulator, meas: Measurement) -> np.ndarray:
    """(x_p, y_p, phi_p) from the driven chain's joints and tip deflection (closure)."""
    n, d = m.n, m.driven_chain - 1
    rho, th, php, w = meas.q[d], meas.q[n + d], meas.q[2 * n], meas.w[d]
    ch, r = m.chains[d], m.platform.attachment_radius
    L, ang = rho + m.link.length, ch.attachment_angle + php
    return np.array([ch.base_joint[0] + L * math.cos(th) - w * math.sin(th) - r * math.cos(ang),
                     ch.base_joint[1] + L * math.sin(th) + w * math.cos(th) - r * math.sin(ang),
                     php])


def platform_rate(m: Manipulator, meas: Measurement) -> np.ndarray:
    """(x_p', y_p', phi_p') from the driven chain's joints and tip deflection: the platform
    P = A_d + (rho_d + l) e(theta_d) + w_d n(theta_d) - r_PC e(phi_d + phi_p), differentiated."""
    n, d = m.n, m.driven_chain - 1
    rho, th, php = meas.q[d], meas.q[n + d], meas.q[2 * n]
    rhod, thd, phpd = meas.qd[d], meas.qd[n + d], meas.qd[2 * n]
    w, wd = meas.w[d], meas.wd[d]
    L, r = rho + m.link.length, m.platform.attachment_radius
    c, s = math.cos(th), math.sin(th)  # e = (c, s), its normal (-s, c): plain floats (3 us)
    ang = m.chains[d].attachment_angle + php
    along, across, spin = rhod - w * thd, L * thd + wd, r * phpd
    return np.array([along * c + across * -s + spin * math.sin(ang),
                     along * s + across * c + spin * -math.cos(ang), phpd])


class Controller:
    """Law (a) 'pd' or (b) 'tip' for manipulator m: call with (t, Measurement) -> efforts.

    rate: the sample rate it is called at (t = k / rate), so the reference terms come from a
    Table a block of samples at a time (the same numbers as without; None: per call).
    plan: the reference it tracks (default m's own); assigning `plan` follows a live change."""

    def __init__(self, m: Manipulator, law: str = "pd", gains: Gains | None = None, *,
                 rate: float | None = None, plan: Plan | None = None):
        if law not in LAWS:
            raise ParameterError(f"controller = {law!r}: must be one of {', '.join(LAWS)}")
        self.m, self.law, self.gains = m, law, gains or Gains()
        self.names = m.actuated
        self.slot = np.array(_joint_slot(m, self.names))
        g = self.gains
        kinds = [name.split("_")[0] for name in self.names]
        table = {"rho": (g.kp_rho, g.kd_rho), "theta": (g.kp_theta, g.kd_theta),
                 "phi": (g.kp_phi, g.kd_phi)}
        self.kp = np.array([table[k][0] for k in kinds])
        self.kd = np.array([table[k][1] for k in kinds])
        self.table = Table(m, rate, platform=law == "tip", plan=plan)

    @property
    def reads_tips(self) -> bool:
        """Whether the law reads the tip deflections (law pd: only the joints)."""
        return self.law == "tip"

    @property
    def plan(self) -> Plan:
        return self.table.plan

    @plan.setter
    def plan(self, plan: Plan) -> None:
        self.table.plan = plan

    def __call__(self, t: float, meas: Measurement) -> np.ndarray:
        ref, k = self.table.at(t)
        error = ref.pos[k] - meas.q[self.slot]
        rate_error = ref.vel[k] - meas.qd[self.slot]
        if self.law == "tip":
            g, jac = self.gains, ref.jacobian[k]
            error = (1.0 - g.alpha) * error + g.alpha * jac @ (ref.pose[k]
                                                              - platform_pose(self.m, meas))
            rate_error = ((1.0 - g.beta) * rate_error
                          + g.beta * jac @ (ref.rate[k] - platform_rate(self.m, meas)))
        return ref.feedforward[k] + self.kp * error + self.kd * rate_error
