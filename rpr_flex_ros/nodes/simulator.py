"""simulator_node: steps the model's flexible n-RPR DAE and publishes the state topics.

Sample k is computed at t_k = k / publish_rate, from the drive of /rpr/actuator_command
(reference_source=topic: waits while the preview does not reach t_k) or from the built-in
reference, so the result never depends on message timing. Publishing is paced to
real_time_factor (or as fast as the model runs). real_time_factor and marker_rate are live
(`ros2 param set`): they change what the wall clock sees, never a sample's values. The node
holds no physics.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from .. import topics
from ..errors import IntegrationError, ParameterError
from ..model.kinematics import Layout, deformed_links, platform_corners
from ..model.solver import Result, Simulation
from . import messages, parameters, process, qos
from .pacing import POLL, Pacer
from .preview import Preview
from .stop import Stop

NAME = "simulator_node"
WAIT_NOTICE = 5.0   # s of waiting between two log lines about it


class SimulatorNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        v = parameters.declare(self, parameters.SIMULATOR, self._on_set)
        self.m = parameters.manipulator(v, parameters.model_values(parameters.SIMULATOR, v))
        self.rate = v["publish_rate"]
        self.pacer = Pacer(self.rate, v["real_time_factor"])
        self.last_k = round(v["duration"] * self.rate) if v["duration"] > 0 else None
        if self.last_k == 0:
            raise ParameterError(f"parameter duration = {v['duration']} s holds no sample at "
                                 f"publish_rate = {self.rate:g} Hz")
        self._on_set({"marker_rate": v["marker_rate"]})
        self.subscribers = v["wait_for_subscribers"]
        self.source = v["reference_source"]
        if self.source == "internal":
            parameters.check_reachable(self.m)
        m = self.m
        names = {topics.JOINT_STATES: topics.joint_names(m.n),
                 topics.MODAL_STATES: topics.modal_names(m.n, m.r),
                 topics.TIP_DEFLECTION: topics.link_names(m.n)}
        self.pub = {t: self.create_publisher(messages.message_type(t), t.name, qos.STATE)
                    for t in topics.SIMULATOR_TOPICS}
        self.msg = {t: messages.new(t, names.get(t, ())) for t in topics.SIMULATOR_TOPICS
                    if t is not topics.MARKERS}  # refilled for every sample
        lay = Layout(m.n, m.r)  # where each published joint sits in X, found once
        self.joints = np.array(messages.joint_indices(lay))
        self.modal = slice(lay.eta(0).start, lay.size)
        self.preview = Preview()
        if self.source == "topic":
            self.drive_names = topics.drive_names(m.driven_chain)
            self.create_subscription(messages.message_type(topics.ACTUATOR_COMMAND),
                                     topics.ACTUATOR_COMMAND.name, self._on_command,
                                     qos.COMMAND_SUBSCRIPTION)
        self.executor_ = SingleThreadedExecutor()
        self.executor_.add_node(self)
        self.spinner = threading.Thread(target=self.executor_.spin, daemon=True)
        self.spinner.start()

    def _on_command(self, msg) -> None:
        if list(msg.joint_names) != self.drive_names:
            self.get_logger().error(f"ignoring {topics.ACTUATOR_COMMAND.name} for joints "
                                    f"{list(msg.joint_names)}, expected {self.drive_names}",
                                    throttle_duration_sec=WAIT_NOTICE)
            return
        self.preview.add(*messages.command_samples(msg))

    def _on_set(self, live: dict) -> None:
        """Live parameters (ranges already checked by their descriptors): always accepted."""
        if "real_time_factor" in live:
            self.pacer.rtf = live["real_time_factor"]
        if "marker_rate" in live:
            rate = live["marker_rate"]
            self.marker_every = max(1, round(self.rate / rate)) if rate > 0 else 0
        return None

    # ------------------------------------------------------------------ main loop

    def run(self, stop: Stop) -> None:
        m = self.m
        self.get_logger().info(
            f"{m.name}: n = {m.n}, r = {m.r}, {self.rate:g} Hz, real-time factor "
            f"{self.pacer.rtf:g}, reference {self.source}, "
            + (f"until t = {self.last_k / self.rate:g} s" if self.last_k else "until stopped"))
        if not process.wait_for_subscribers(self, self.pub[topics.PLATFORM_POSE],
                                            self.subscribers, stop):
            return
        if self.source == "topic":
            # /clock at t = 0 first, once the trajectory node listens: one left at a later time
            # by an earlier run sees the clock go back and sends the preview from t = 0 again.
            if not process.wait_for_subscribers(self, self.pub[topics.CLOCK], 1, stop):
                return
            self.pub[topics.CLOCK].publish(messages.set_clock(self.msg[topics.CLOCK], 0))
        drive = self._drive(0, stop)
        if stop.requested:
            return
        sim = Simulation(m, drive0=drive)
        self._publish(0, sim.current())
        self.get_logger().info("publishing from t = 0")
        wall0, k = time.monotonic(), 0
        self.pacer.start()
        while not stop.requested and (self.last_k is None or k < self.last_k):
            drive = self._drive(k + 1, stop)
            if stop.requested:
                break
            k += 1
            res = sim.advance(k / self.rate, drive)
            self.pacer.wait(k, stop)
            self._publish(k, res)
        wall = time.monotonic() - wall0
        self.get_logger().info(
            f"stopped at t = {k / self.rate:g} s after {k + 1} samples in {wall:.3f} s wall: "
            f"real-time factor {k / self.rate / wall if wall > 0 else float('inf'):.3f}")

    def _drive(self, k: int, stop):
        """(pos, vel, acc) of the moving constraints at t_k: None = built-in reference."""
        if self.source == "internal":
            return None
        t_ns = messages.sample_ns(k, self.rate)
        sample, polls = self.preview.wait(t_ns, 0.0), 0
        while sample is None and not stop.requested:
            if (k == 0 and polls == 0) or (polls and polls % round(WAIT_NOTICE / POLL) == 0):
                span = self.preview.span_ns()
                have = (f"have {span[0] / messages.NS:g}..{span[1] / messages.NS:g} s"
                        if span else "none yet")
                self.get_logger().info(f"waiting for {topics.ACTUATOR_COMMAND.name} to reach "
                                       f"t = {t_ns / messages.NS:g} s ({have})")
            sample, polls = self.preview.wait(t_ns, POLL), polls + 1
        self.preview.discard_before(t_ns)
        return sample

    def _publish(self, k: int, res: Result) -> None:
        x, xd, act = res.x[0], res.xd[0], res.actuator[0]
        if not np.isfinite(x.sum() + xd.sum() + act.sum()):  # a NaN or inf anywhere
            raise IntegrationError(f"non-finite state at t = {k / self.rate:g} s; nothing "
                                   "published for it")
        m, pub, msg, joints, modal = self.m, self.pub, self.msg, self.joints, self.modal
        t_ns = messages.sample_ns(k, self.rate)
        effort = np.zeros(len(joints))
        d = m.driven_chain - 1
        # force on rho_d (N), torque on theta_d (N m), torque holding phi_p (N m)
        effort[d], effort[m.n + d], effort[-1] = act
        if k or self.source == "internal":  # in topic runs clock 0 went out before the drive
            pub[topics.CLOCK].publish(messages.set_clock(msg[topics.CLOCK], t_ns))
        for topic, *values in (
                (topics.JOINT_STATES, x[joints], xd[joints], effort),
                (topics.MODAL_STATES, x[modal], xd[modal]),
                (topics.TIP_DEFLECTION, res.tip_deflection[0], res.tip_rate[0])):
            pub[topic].publish(messages.set_joint_state(msg[topic], t_ns, *values))
        pub[topics.PLATFORM_POSE].publish(messages.set_pose(msg[topics.PLATFORM_POSE], t_ns,
                                                            *res.pose[0]))
        if self.marker_every and k % self.marker_every == 0:
            pub[topics.MARKERS].publish(messages.markers(
                messages.time_msg(t_ns), deformed_links(m, x), platform_corners(m, x)))

    def close(self) -> None:
        self.executor_.shutdown(timeout_sec=1.0)
        self.spinner.join(timeout=1.0)
        self.destroy_node()


def main(args=None, stop=None) -> int:
    """Run the node (console script: nodes.start.simulator, which makes stop first)."""
    return process.run(NAME, SimulatorNode, args, stop)
