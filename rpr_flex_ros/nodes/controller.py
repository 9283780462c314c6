"""controller_node: a control law of rpr_flex_ros.control in the loop of the simulator.

For every state sample (the /rpr/joint_states of one stamp t_k, with the /rpr/tip_deflection
of the same stamp if its law reads them) it publishes /rpr/effort_command stamped t_k with
the law's efforts for the actuated joints, the same numbers the offline closed loop
(control.loop) computes from the same state. The law, its gains and the model it reads
(manipulator, overrides, modes) are parameters; the node holds no physics. Topic names are
relative, like the simulator's: a pipeline in a namespace keeps its loop to itself.

The reference follows the trajectory node's live changes (`ros2 param set /trajectory_node
radius ...`): each list of accepted changes on /rpr/trajectory_changes replaces the plan the
law tracks, so the two nodes blend alike. A change whose blend starts before the last sample
this node answered came too late for those samples: one error line says so.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from rclpy.node import Node

from .. import schema, topics
from ..control.laws import Controller, Measurement, gains_from
from ..errors import ParameterError, WorkspaceError
from ..model.trajectory import Plan
from . import claim, messages, parameters, process, qos
from .preview import identity
from .stop import POLL, Stop
from .waiting import NOTICE

NAME = claim.CONTROLLER


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        v = parameters.declare(self, parameters.CONTROLLER)
        self.m = parameters.manipulator(v, {"actuation.mode": "effort"},
                                        modes=v["modes"])
        gains = gains_from(dict(schema.parse_override(g) for g in v["gains"] or ()))
        self.rate = v["publish_rate"]
        self.law = Controller(self.m, v["law"], gains, rate=self.rate)
        self.pub = self.create_publisher(messages.message_type(topics.EFFORT_COMMAND),
                                         topics.EFFORT_COMMAND.relative,
                                         qos.publisher(topics.EFFORT_COMMAND))
        self.msg = messages.new(topics.EFFORT_COMMAND, self.m.actuated)
        self.joints: dict[int, tuple] = {}
        # law pd reads no tips: one message less to receive per sample
        self.tips: dict[int, tuple] | None = {} if self.law.reads_tips else None
        self.no_tips = np.zeros(self.m.n)
        self.lock = threading.Lock()
        self.answered = -1.0  # s: the sample last answered (back to 0 on a reset)
        self.create_subscription(messages.message_type(topics.TRAJECTORY_CHANGES),
                                 topics.TRAJECTORY_CHANGES.relative, self._on_changes,
                                 qos.subscriber(topics.TRAJECTORY_CHANGES))
        for topic, store in ((topics.JOINT_STATES, self.joints),
                             (topics.TIP_DEFLECTION, self.tips)):
            if store is not None:
                self.create_subscription(messages.message_type(topic), topic.relative,
                                         lambda msg, s=store: self._on_state(s, msg),
                                         qos.subscriber(topic))

    def _on_state(self, store, msg) -> None:
        """Callbacks answer at once: a lockstep round trip is DDS latency, not a poll."""
        with self.lock:
            store[messages.to_ns(msg.header.stamp)] = (np.array(msg.position),
                                                       np.array(msg.velocity))
        self._answer()

    def _on_changes(self, msg) -> None:
        """Track the trajectory node's plan: its starting circle must be this node's."""
        log = self.get_logger()
        try:
            trajectory, rows = messages.read_trajectory_changes(msg)
            if trajectory != identity(self.m)[1]:
                raise ValueError(f"they change a circle (trajectory={trajectory}) that is not "
                                 f"this node's (trajectory={identity(self.m)[1]}): start both "
                                 "nodes with the same manipulator, overrides and circle")
            plan, blend = Plan(self.m), parameters.BLEND_TIME
            for start, blend_time, fields in rows:
                if not start >= 0.0:
                    raise ValueError(f"start_s = {start:g} s is before t = 0")
                if not blend.lo <= blend_time <= blend.hi:
                    raise ValueError(f"blend_time_s = {blend_time:g} s is not {blend.limits()}")
                plan = plan.changed(start, blend_time, **fields)
            plan.check_reachable()
        except (ValueError, ParameterError, WorkspaceError) as exc:
            log.error(f"ignoring {topics.TRAJECTORY_CHANGES.name}: {exc}",
                      throttle_duration_sec=NOTICE)
            return
        with self.lock:
            new = plan.changes[len(self.law.plan.changes):] \
                if plan.changes[:len(self.law.plan.changes)] == self.law.plan.changes \
                else plan.changes
            late = [c.start for c in new if c.start <= self.answered]
            self.law.plan = plan
            answered = self.answered
        if late:
            log.error(f"trajectory change from t = {min(late):g} s came after this node had "
                      f"answered t = {answered:g} s: those samples tracked the former "
                      "reference")
        for c in new:
            log.info(f"following the trajectory change from t = {c.start:g} s over "
                     f"{c.blend_time:g} s")

    def _answer(self) -> None:
        """Publish the efforts of every sample whose state messages are in."""
        if self.pub.get_subscription_count() < 1:
            return  # a command now could be lost: answer once the simulator listens
        with self.lock:
            ready = set(self.joints) if self.tips is None else set(self.joints) & set(self.tips)
            for t_ns in sorted(ready):
                q, qd = self.joints.pop(t_ns)
                # law pd never reads w, wd: zeros of the right size stand in
                w, wd = self.tips.pop(t_ns) if self.tips is not None else (self.no_tips,) * 2
                t = messages.sample_index(t_ns, self.rate) / self.rate
                u = self.law(t, Measurement(q, qd, w, wd))
                self.pub.publish(messages.set_effort(self.msg, t_ns, u))
                self.answered = t

    def run(self, stop: Stop, spinner: process.Spinner) -> None:
        spinner.start()
        self.get_logger().info(f"{self.m.name}: law {self.law.law} on "
                               f"{', '.join(self.m.actuated)} at {self.rate:g} Hz")
        while not stop.requested:
            spinner.check()
            time.sleep(POLL)
            self._answer()  # samples that came before the simulator's subscription matched

    def close(self) -> None:
        self.destroy_node()


def main(args=None, stop=None) -> int:
    """Run the node (console script: nodes.start.controller, which makes stop first)."""
    return process.run(NAME, ControllerNode, args, stop)
