"""controller_node: a control law of rpr_flex_ros.control in the loop of the simulator.

For every state sample (the /rpr/joint_states of one stamp t_k, with the /rpr/tip_deflection
of the same stamp if its law reads them) it publishes /rpr/effort_command stamped t_k with
the law's efforts for the actuated joints, the same numbers the offline closed loop
(control.loop) computes from the same state. The law, its gains and the model it reads
(manipulator, overrides, modes) are parameters; the node holds no physics. Topic names are
relative, like the simulator's: a pipeline in a namespace keeps its loop to itself.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from rclpy.node import Node

from .. import topics
from ..control.laws import Controller, Measurement, gains_from
from ..model import params
from . import messages, parameters, process, qos
from .simulator import POLL
from .stop import Stop

NAME = "controller_node"


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        v = parameters.declare(self, parameters.CONTROLLER)
        self.m = parameters.manipulator(v, {"actuation.mode": "effort"},
                                        modes=v["modes"])
        gains = gains_from(dict(params.parse_override(g) for g in v["gains"] or ()))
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
