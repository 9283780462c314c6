"""simulator_node's outputs: one sample on the state topics and on the views of it (/tf, the
URDF joint state, /rpr/markers), published in one place (a new output joins here). The
per-sample state messages go out as CDR bytes laid out once (nodes.cdr), the views as
messages made once and refilled; the node holds no physics, so what a topic carries is
computed by the model (kinematics, frames) from the sample's state.

The views: /robot_description (the URDF, model/urdf.py) and /tf_static go out latched once;
/tf and /rpr/urdf_joint_states every round(publish_rate / tf_rate)-th sample, /rpr/markers
every round(publish_rate / marker_rate)-th (the reference's and the platform's recent paths
in every PATH_EVERY-th), both stamped like the state, with the link deflections drawn
deflection_exaggeration times larger (tips and platform stay true). Frame
names carry the prefix of the node's namespace (model.frames.frame_prefix), so two robots on
one graph do not collide; every header names the pipeline's base frame.
"""
from __future__ import annotations

import numpy as np
from std_msgs.msg import String

from .. import topics
from ..errors import IntegrationError
from ..model.frames import Frames, frame_prefix
from ..model.kinematics import deformed_links, driven_pose, platform_corners, tip_deflections
from ..model.layout import Layout
from ..model.solver import Result
from ..model.urdf import urdf
from . import cdr, messages, qos
from .tf import TF2_MISSING, TfMessages

TRAIL_POINTS = 100  # points of each drawn path: one revolution of a 10 Hz circle at 1 kHz
PATH_EVERY = 10     # marker arrays between two that carry the paths (5 Hz at the defaults)


def every(rate: float, per_second: float) -> int:
    """Every how many samples an output of `per_second` per second of sim time goes out at
    publish rate `rate` (0: never)."""
    return max(1, round(rate / per_second)) if per_second > 0 else 0


class Trail:
    """The last TRAIL_POINTS rows (of `width` values) kept every `step`-th sample: a path to
    draw. A restart at sample 0 fills it with the first row (no line back to the old run)."""

    def __init__(self, step: int, width: int) -> None:
        self.step, self.rows = step, np.zeros((TRAIL_POINTS, width))

    def add(self, k: int, row) -> None:
        """Sample k's row, kept if k is a multiple of the step."""
        if k == 0:
            self.rows[:] = row
        elif k % self.step == 0:
            self.rows[:-1] = self.rows[1:]
            self.rows[-1] = row


class SampleOutputs:
    """own_reference: the drive source's reference is the node's own (reference_source
    internal), published on /rpr/reference_pose with each sample."""

    def __init__(self, node, m, rate: float, own_reference: bool = False) -> None:
        self.m, self.rate = m, rate
        self.frames = Frames(m, frame_prefix(node.get_namespace()))
        base = self.frames.base
        lay = Layout(m.n, m.r)  # where each published joint sits in X, found once
        names = {topics.JOINT_STATES: lay.joint_names, topics.MODAL_STATES: lay.modal_names,
                 topics.TIP_DEFLECTION: topics.link_names(m.n)}
        state = topics.SIMULATOR_TOPICS + ((topics.REFERENCE_POSE,) if own_reference else ())
        self.pub = {t: node.create_publisher(messages.message_type(t), t.relative,
                                             qos.publisher(t))
                    for t in state}
        self.cdr = {topics.CLOCK: cdr.Clock(), topics.PLATFORM_POSE: cdr.PoseStamped(base),
                    topics.REFERENCE_POSE: cdr.PoseStamped(base),
                    **{t: cdr.JointState(
                        names[t], cdr.STATE if t is topics.JOINT_STATES else cdr.MOTION, base)
                       for t in names}}
        self.own_reference = own_reference
        self.joints = np.array(lay.joints)
        self.modal = slice(lay.eta(0).start, lay.size)
        if m.effort_mode:
            self.effort_slots = [lay.joint_names.index(j) for j in m.actuated]
        self._views(node)

    def _views(self, node) -> None:
        """The description (latched, once) and the per-sample views' messages."""
        m, frames = self.m, self.frames
        self.tf = TfMessages(frames)
        self.exaggeration = 1.0
        self.marker_msg = [None, None]  # without, with the paths: made once, refilled
        self.marker_every = self.tf_every = 0  # every n-th sample carries them (0: none)
        view_topics = (topics.ROBOT_DESCRIPTION, topics.URDF_JOINT_STATES) + (
            (topics.TF, topics.TF_STATIC) if self.tf.available else ())
        self.views = {t: node.create_publisher(messages.message_type(t), t.relative,
                                               qos.publisher(t)) for t in view_topics}
        self.views[topics.ROBOT_DESCRIPTION].publish(String(data=urdf(frames)))
        if self.tf.available:
            self.views[topics.TF_STATIC].publish(self.tf.static(0))
        else:
            node.get_logger().info(TF2_MISSING)
        # the paths drawn: the platform's, and the reference's where the drive prescribes it
        span = 1.0 / m.trajectory.frequency if m.trajectory.frequency > 0 else 1.0
        step = max(1, round(span * self.rate / TRAIL_POINTS))
        self.trails = {messages.PLATFORM_PATH: Trail(step, 2)}
        if not m.effort_mode:  # a prescribed drive's desired pose; effort mode: a controller's
            self.trails[messages.REFERENCE_PATH] = Trail(step, 3)

    def set_rates(self, marker_rate: float | None = None, tf_rate: float | None = None) -> None:
        """Live: how often the markers and /tf (with the URDF joint state) go out."""
        if marker_rate is not None:
            self.marker_every = every(self.rate, marker_rate)
        if tf_rate is not None:
            self.tf_every = every(self.rate, tf_rate)

    def set_exaggeration(self, value: float) -> None:
        """Live: the link deflections drawn value times larger (/tf segments, markers)."""
        self.exaggeration = float(value)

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
        while the rest goes out), then on the views due at k; clock False: its /clock went
        out before."""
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
        pose = res.pose[0]
        pub[topics.PLATFORM_POSE].publish(out[topics.PLATFORM_POSE].encode(t_ns, *pose))
        if self.own_reference:
            pub[topics.REFERENCE_POSE].publish(out[topics.REFERENCE_POSE].encode(
                t_ns, *res.reference[0]))
        self._publish_views(k, t_ns, res, pose)

    def _publish_views(self, k: int, t_ns: int, res: Result, pose) -> None:
        """The views due at sample k: the paths' points, /tf with the URDF joint state,
        the markers."""
        x, trails = res.x[0], self.trails
        trails[messages.PLATFORM_PATH].add(k, pose[:2])
        if messages.REFERENCE_PATH in trails:  # the drive's rows: posed when drawn
            trails[messages.REFERENCE_PATH].add(k, res.drive[0])
        if self.tf_every and k % self.tf_every == 0:
            self.tf.fill(t_ns, x, self.exaggeration)
            if self.tf.available:
                self.views[topics.TF].publish(self.tf.moving())
            self.views[topics.URDF_JOINT_STATES].publish(self.tf.joints)
        if self.marker_every and k % self.marker_every == 0:
            m = self.m
            links = deformed_links(m, x, exaggeration=self.exaggeration)
            corners = platform_corners(m, x)
            # the paths (TRAIL_POINTS each) go with every PATH_EVERY-th array only: RViz and
            # Foxglove keep a marker until it is replaced, and they cost most to publish
            with_paths = k % (self.marker_every * PATH_EVERY) == 0
            paths = {ns: driven_pose(m, t.rows)[:, :2] if ns == messages.REFERENCE_PATH
                     else t.rows for ns, t in trails.items()} if with_paths else None
            if self.marker_msg[with_paths] is None:
                self.marker_msg[with_paths] = messages.markers(self.frames.base, links, corners,
                                                               paths)
            self.pub[topics.MARKERS].publish(messages.set_markers(
                self.marker_msg[with_paths], t_ns, links, corners, paths))
