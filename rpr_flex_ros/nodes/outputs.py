"""simulator_node's state topics: one sample, published in one place (a new output joins
here). The per-sample messages go out as CDR bytes laid out once (nodes.cdr), the markers
as a message made once and refilled; the node holds no physics, so what a topic carries is
computed by the model (kinematics) from the sample's state."""
from __future__ import annotations

import numpy as np

from .. import topics
from ..errors import IntegrationError
from ..model.kinematics import deformed_links, platform_corners, tip_deflections
from ..model.layout import Layout
from ..model.solver import Result
from . import cdr, messages, qos


class SampleOutputs:
    """The state topics' publishers and messages, and how a sample fills them."""
    def __init__(self, node, m, rate: float) -> None:
        self.m, self.rate = m, rate
        lay = Layout(m.n, m.r)  # where each published joint sits in X, found once
        names = {topics.JOINT_STATES: lay.joint_names, topics.MODAL_STATES: lay.modal_names,
                 topics.TIP_DEFLECTION: topics.link_names(m.n)}
        self.pub = {t: node.create_publisher(messages.message_type(t), t.relative,
                                             qos.publisher(t))
                    for t in topics.SIMULATOR_TOPICS}
        self.cdr = {topics.CLOCK: cdr.Clock(), topics.PLATFORM_POSE: cdr.PoseStamped(),
                    **{t: cdr.JointState(names[t], effort=t is topics.JOINT_STATES)
                       for t in names}}
        self.marker_msg = None  # made from the first marker sample, then refilled
        self.marker_every = 0   # every marker_every-th sample carries markers (0: none)
        self.joints = np.array(lay.joints)
        self.modal = slice(lay.eta(0).start, lay.size)
        if m.effort_mode:
            self.effort_slots = [lay.joint_names.index(j) for j in m.actuated]

    def set_marker_rate(self, rate: float) -> None:
        """Markers on every round(publish_rate / rate)-th sample (rate 0: none)."""
        self.marker_every = max(1, round(self.rate / rate)) if rate > 0 else 0

    def check(self, k: int, res: Result) -> None:
        """IntegrationError for a sample with a NaN or inf anywhere (before any of it goes
        out)."""
        if not np.isfinite(res.x[0].sum() + res.xd[0].sum() + res.actuator[0].sum()):
            raise IntegrationError(f"non-finite state at t = {k / self.rate:g} s; nothing "
                                   "published for it")

    def clock(self, t_ns: int) -> None:
        """Publish /clock at t_ns."""
        self.pub[topics.CLOCK].publish(self.cdr[topics.CLOCK].encode(t_ns))

    def publish(self, k: int, res: Result, clock: bool = True) -> None:
        """Sample k on every state topic (a lockstep controller's inputs first: it computes
        while the rest goes out); clock False: its /clock went out before."""
        x, xd, act = res.x[0], res.xd[0], res.actuator[0]
        m, pub, out, joints, modal = self.m, self.pub, self.cdr, self.joints, self.modal
        t_ns = messages.sample_ns(k, self.rate)
        effort = np.zeros(len(joints))
        if m.effort_mode:  # the applied (saturated) efforts
            effort[self.effort_slots] = act
        else:  # force on rho_d (N), torque on theta_d (N m), torque holding phi_p (N m)
            d = m.driven_chain - 1
            effort[d], effort[m.n + d], effort[-1] = act
        tip, tip_rate = tip_deflections(m, np.stack([x, xd]))  # Result.tip_*, in one call
        for topic, *values in (
                (topics.JOINT_STATES, x[joints], xd[joints], effort),
                (topics.TIP_DEFLECTION, tip, tip_rate),
                (topics.MODAL_STATES, x[modal], xd[modal])):
            pub[topic].publish(out[topic].encode(t_ns, *values))
        if clock:
            self.clock(t_ns)
        pub[topics.PLATFORM_POSE].publish(out[topics.PLATFORM_POSE].encode(t_ns, *res.pose[0]))
        if self.marker_every and k % self.marker_every == 0:
            links, corners = deformed_links(m, x), platform_corners(m, x)
            if self.marker_msg is None:
                self.marker_msg = messages.markers(links, corners)
            pub[topics.MARKERS].publish(messages.set_markers(self.marker_msg, t_ns, links,
                                                             corners))
