"""controller_node: a controller plugin (control.plugin) in the loop of the simulator.

For every state sample (the messages of one stamp t_k on each topic its plugin reads:
/rpr/joint_states, and /rpr/tip_deflection, /rpr/modal_states if it reads them) it publishes
/rpr/effort_command stamped t_k with the plugin's efforts for the actuated joints, the same
numbers the offline closed loop (control.loop) computes from the same state. The plugin
(parameter law: pd, tip, an installed plugin's name or module:Class), its gains (parameters
gains.NAME, declared from the plugin's Gains with their units and ranges) and the model it
reads (manipulator, overrides, modes) are parameters; the node holds no physics. It runs the
plugin behind the guarded runner (control.runner): a failing update ends it with exit 2 and
one line, a watchdog outside the callback's thread ends it when one never returns
(update_timeout). Topic names are relative, like the simulator's: a pipeline in a namespace
keeps its loop to itself.

Every message from outside is checked before it is used: a state message must carry the
names the simulator publishes, one finite position and velocity each (otherwise it is
ignored with one error line); the samples waiting for their other topic are at most
MAX_PENDING (the oldest dropped first, with one warning); a trajectory change list is
decoded within bounds (messages.read_trajectory_changes) and checked in bounded time
(Plan.check_reachable).

The reference follows the trajectory node's live changes (`ros2 param set /trajectory_node
radius ...`): each list of accepted changes on /rpr/trajectory_changes replaces the plan the
plugin tracks (Plugin.follow), so the two nodes blend alike. A change whose blend starts
before the last sample this node answered came too late for those samples: one error line
says so. A sample at t = 0 after others (a simulator reset) resets the plugin first.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from rclpy.node import Node

from .. import topics
from ..control import loading
from ..control.plugin import JOINTS, MODES, STATE_TOPICS, TIPS, Signals, State
from ..control.runner import Runner
from ..model.frames import base_frame
from . import cdr, claim, messages, parameters, process, qos
from .changes import Changes
from .stop import POLL, Stop
from .waiting import NOTICE

NAME = claim.CONTROLLER
MAX_PENDING = 100  # samples held per state topic while their other topic is awaited


class ControllerNode(Node):
    """controller_node: a control law between /rpr/joint_states and /rpr/effort_command."""
    def __init__(self) -> None:
        super().__init__(NAME)
        log = self.get_logger()
        found = {}

        def gains_of_law(values):
            found["cls"] = loading.find(values["law"], log)
            return parameters.gain_specs(found["cls"])

        v = parameters.declare(self, parameters.CONTROLLER, then=gains_of_law)
        self.m = parameters.manipulator(v, {"actuation.mode": "effort"},
                                        modes=v["modes"])
        self.rate, self.name = v["publish_rate"], v["law"]
        gains = parameters.gains_of(found["cls"], v)
        self.changes = Changes(self.m, log)
        plugin = loading.configured(self.m, self.name, gains, rate=self.rate,
                                    plan=self.changes.plan, log=log)
        self.runner = Runner(plugin, self.name, timeout=v["update_timeout"], log=log,
                             expire=lambda message: process.abandon(self, message))
        self.pub = self.create_publisher(messages.message_type(topics.EFFORT_COMMAND),
                                         topics.EFFORT_COMMAND.relative,
                                         qos.publisher(topics.EFFORT_COMMAND))
        # the command as CDR bytes laid out once, as the in-process loop sends it
        self.msg = cdr.JointState(self.m.actuated, cdr.EFFORTS, base_frame(self.get_namespace()))
        # one store per kind of state the plugin reads: stamp (ns) -> (position, velocity)
        self.reads = sorted(plugin.reads | {JOINTS})
        self.names = {kind: plugin.description.names(kind) for kind in self.reads}
        self.stores: dict[str, dict[int, tuple]] = {kind: {} for kind in self.reads}
        self.lock = threading.Lock()
        self.answered = -1.0  # s: the sample last answered (-1: none yet)
        self.create_subscription(messages.message_type(topics.TRAJECTORY_CHANGES),
                                 topics.TRAJECTORY_CHANGES.relative, self._on_changes,
                                 qos.subscriber(topics.TRAJECTORY_CHANGES))
        for kind in self.reads:  # only what the plugin reads: one delivery less per topic
            topic = STATE_TOPICS[kind]
            self.create_subscription(messages.message_type(topic), topic.relative,
                                     lambda msg, k=kind: self._on_state(k, msg),
                                     qos.subscriber(topic))

    def _checked(self, kind: str, msg) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) of a state message; ValueError unless it names exactly the
        simulator's entries of that kind, in its order, with one finite value each."""
        names = self.names[kind]
        if tuple(msg.name) != names:
            shown = ", ".join(list(msg.name)[:8]) + (", ..." if len(msg.name) > 8 else "")
            raise ValueError(f"names [{shown}] are not this model's [{', '.join(names)}]")
        position, velocity = np.array(msg.position, float), np.array(msg.velocity, float)
        if position.shape != (len(names),) or velocity.shape != (len(names),):
            raise ValueError(f"{position.size} positions and {velocity.size} velocities for "
                             f"{len(names)} names")
        if not (np.isfinite(position).all() and np.isfinite(velocity).all()):
            raise ValueError("a position or velocity is not finite")
        return position, velocity

    def _on_state(self, kind: str, msg) -> None:
        """Callbacks answer at once: a lockstep round trip is DDS latency, not a poll."""
        try:
            values = self._checked(kind, msg)
        except ValueError as exc:
            self.get_logger().error(f"ignoring {STATE_TOPICS[kind].name}: {exc}",
                                    throttle_duration_sec=NOTICE)
            return
        with self.lock:
            store = self.stores[kind]
            store[messages.to_ns(msg.header.stamp)] = values
            if len(store) > MAX_PENDING:
                dropped = min(store)
                del store[dropped]
                self.get_logger().warning(
                    f"{STATE_TOPICS[kind].name}: more than {MAX_PENDING} samples without their "
                    f"other state topics; dropping the oldest (t = {dropped / messages.NS:g} s)"
                    " and those after it (said once)", once=True)
        self._answer()

    def _on_changes(self, msg) -> None:
        """Track the trajectory node's plan (nodes.changes): its starting circle must be
        this node's."""
        plan = self.changes.check(msg)
        if plan is None:
            return
        with self.lock:
            self.runner.follow(plan)
            self.changes.adopt(plan, self.answered)

    def _answer(self, wait: bool = True) -> None:
        """Publish the efforts of every sample whose state messages are all in. wait False
        (the main loop's poll): nothing if a callback is answering (it may be in a long
        update, and the main loop must still see a stop)."""
        if self.pub.get_subscription_count() < 1:
            return  # a command now could be lost: answer once the simulator listens
        if not self.lock.acquire(blocking=wait):
            return
        try:
            ready = set.intersection(*(set(s) for s in self.stores.values()))
            for t_ns in sorted(ready):
                parts = {kind: Signals(self.names[kind], *self.stores[kind].pop(t_ns))
                         for kind in self.reads}
                if t_ns == 0 and self.answered >= 0:  # the run restarted (a reset)
                    self.get_logger().info("the run restarted at t = 0: controller reset")
                    self.runner.reset()
                t = messages.sample_index(t_ns, self.rate) / self.rate
                u = self.runner(t, State(parts[JOINTS], parts.get(TIPS), parts.get(MODES)))
                self.pub.publish(self.msg.encode(t_ns, u))
                self.answered = t
        finally:
            self.lock.release()

    def run(self, stop: Stop, spinner: process.Spinner) -> None:
        """Spin until stop; the law answers each state in its callback."""
        spinner.start()
        self.get_logger().info(f"{self.m.name}: controller {self.name} on "
                               f"{', '.join(self.m.actuated)} at {self.rate:g} Hz, reading "
                               f"{', '.join(STATE_TOPICS[k].name for k in self.reads)}")
        while not stop.requested:
            spinner.check()
            time.sleep(POLL)
            self._answer(wait=False)  # samples that came before the simulator's subscription

    def close(self) -> None:
        """Log the update latencies, close the runner, destroy the node."""
        f = self.runner.figures()
        if f["updates"]:
            self.get_logger().info(
                f"controller {self.name}: {f['updates']} updates, latency median "
                f"{f['latency_median_ms']:.3g} ms, p99 {f['latency_p99_ms']:.3g} ms, worst "
                f"{f['latency_worst_ms']:.3g} ms, {f['deadline_misses']} slower than the "
                f"{1e3 / self.rate:g} ms sample")
        self.runner.close()
        self.destroy_node()


def main(args=None, stop=None) -> int:
    """Run the node (console script: nodes.start.controller, which makes stop first)."""
    return process.run(NAME, ControllerNode, args, stop)
