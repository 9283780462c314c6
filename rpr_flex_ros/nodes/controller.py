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

import os
import threading
import time

import numpy as np
from rclpy.node import Node

from .. import topics
from ..control import loading
from ..control.plugin import JOINTS, MODES, STATE_TOPICS, TIPS, Signals, State, gain_fields
from ..control.runner import Runner
from ..errors import ControllerError, ParameterError, WorkspaceError
from ..model.trajectory import Plan
from . import messages, parameters, process, qos
from .preview import identity
from .stop import POLL, Stop
from .waiting import NOTICE

NAME = "controller_node"
MAX_PENDING = 100  # samples held per state topic while their other topic is awaited
MAX_CHANGE_LINES = 3  # new trajectory changes logged one by one; more: in one line
GAIN_TYPES = (float, int, bool, str)  # what a gain can be as a ROS parameter


def _gain_specs(cls) -> tuple:
    """The parameters gains.NAME of a plugin class."""
    for f in gain_fields(cls):
        if type(f.default) not in GAIN_TYPES:
            raise ControllerError(f"controller {cls.__name__}: gain {f.name} = {f.default!r} "
                                  "cannot be a ROS parameter (float, int, bool or str)")
    return tuple(parameters.gain_spec(f) for f in gain_fields(cls))


class ControllerNode(Node):
    """controller_node: a control law between /rpr/joint_states and /rpr/effort_command."""
    def __init__(self) -> None:
        super().__init__(NAME)
        log = self.get_logger()
        found = {}

        def gains_of_law(values):
            found["cls"] = loading.find(values["law"], log)
            return _gain_specs(found["cls"])

        v = parameters.declare(self, parameters.CONTROLLER, then=gains_of_law)
        self.m = parameters.manipulator(v, {"actuation.mode": "effort"},
                                        modes=v["modes"])
        self.rate, self.name = v["publish_rate"], v["law"]
        gains = {f.name: v[f"gains.{f.name}"] for f in gain_fields(found["cls"])}
        self.plan = Plan(self.m)
        plugin = loading.configured(self.m, self.name, gains, rate=self.rate, plan=self.plan,
                                    log=log)
        self.runner = Runner(plugin, self.name, timeout=v["update_timeout"], log=log,
                             expire=self._expire)
        self.pub = self.create_publisher(messages.message_type(topics.EFFORT_COMMAND),
                                         topics.EFFORT_COMMAND.relative,
                                         qos.publisher(topics.EFFORT_COMMAND))
        self.msg = messages.new(topics.EFFORT_COMMAND, self.m.actuated)
        # one store per kind of state the plugin reads: stamp (ns) -> (position, velocity)
        self.reads = sorted(plugin.reads | {JOINTS})
        self.names = {kind: plugin.description.names(kind) for kind in self.reads}
        self.stores: dict[str, dict[int, tuple]] = {kind: {} for kind in self.reads}
        self.lock = threading.Lock()
        self.answered = -1.0  # s: the sample last answered (-1: none yet)
        self.changes_text: str | None = None  # the change list followed, as received
        self.create_subscription(messages.message_type(topics.TRAJECTORY_CHANGES),
                                 topics.TRAJECTORY_CHANGES.relative, self._on_changes,
                                 qos.subscriber(topics.TRAJECTORY_CHANGES))
        for kind in self.reads:  # only what the plugin reads: one delivery less per topic
            topic = STATE_TOPICS[kind]
            self.create_subscription(messages.message_type(topic), topic.relative,
                                     lambda msg, k=kind: self._on_state(k, msg),
                                     qos.subscriber(topic))

    def _expire(self, message: str) -> None:
        """The watchdog's way out: an update that never returns cannot be interrupted, and
        the executor cannot be shut down under it, so the process ends here (exit 2)."""
        self.get_logger().error(message)
        os._exit(process.EXIT_ERROR)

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
        """Track the trajectory node's plan: its starting circle must be this node's."""
        log = self.get_logger()
        if msg.data == self.changes_text:
            return  # the list followed already (a repeat costs no work)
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
            old = self.plan.changes
            new = plan.changes[len(old):] if plan.changes[:len(old)] == old else plan.changes
            answered = self.answered
            late = [c.start for c in new if c.start <= answered]
            self.runner.follow(plan)
            self.plan, self.changes_text = plan, msg.data
        if late:
            log.error(f"trajectory change from t = {min(late):g} s came after this node had "
                      f"answered t = {answered:g} s: those samples tracked the former "
                      "reference")
        if len(new) > MAX_CHANGE_LINES:  # one line for a long list, not one per change
            log.info(f"following {len(new)} trajectory changes from t = {new[0].start:g} s "
                     f"to t = {new[-1].start:g} s")
        else:
            for c in new:
                log.info(f"following the trajectory change from t = {c.start:g} s over "
                         f"{c.blend_time:g} s")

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
                self.pub.publish(messages.set_effort(self.msg, t_ns, u))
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
