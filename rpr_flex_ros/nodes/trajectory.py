"""trajectory_node: the circular reference of Eq (22) as topics, driven by /clock.

Checks the circle lies in the workspace of the manipulator (else one error line naming the
chain, exit 2), then sends /rpr/actuator_command previews of the moving constraints
(rho_d, theta_d, phi_p; model.trajectory.driving) at the simulator's sample times
t_k = k / publish_rate, one at start (sim time 0, latched for a simulator that starts
later) and a new one each half horizon of sim time; /rpr/reference_pose carries the desired
pose at every sample time the clock has passed, each once. With wait_for_subscribers = N the
first preview waits until /rpr/reference_pose has N matched subscribers: the simulator,
waiting for that preview, cannot start t = 0 before a recorder hears the reference too.

radius, frequency, orientation and centre are live (`ros2 param set`): the change is checked
for reachability (the blend and one revolution of the new circle, model.trajectory.Plan),
then integrated ahead by the simulator from its current state (nodes/lookahead.py: refused
where a flexible link would carry a chain past its stroke, or without an answer in time)
and, if accepted, blends C2 over blend_time from the end of the preview already sent, so
that preview stays valid; rclpy announces it on /parameter_events, which the recorder keeps.
Every accepted change goes out on /rpr/trajectory_changes (latched, all changes in order),
so a controller_node tracks the same reference, blend start included.
"""
from __future__ import annotations

import math
import time
import uuid

from rclpy.node import Node
from rclpy.parameter import Parameter

from .. import topics
from ..errors import ParameterError, PeerError, WorkspaceError
from ..model.frames import base_frame
from ..model.trajectory import Plan
from . import cdr, claim, lookahead, messages, parameters, process, qos
from .preview import identity
from .sim_state import SimulationStateWatch
from .stop import POLL
from .stop import Stop

NAME = claim.TRAJECTORY


class TrajectoryNode(Node):
    """trajectory_node: the reference and the drive preview from the manipulator file."""
    def __init__(self) -> None:
        # The preview is defined in simulation time: sim time is not optional here.
        super().__init__(NAME, parameter_overrides=[Parameter("use_sim_time", value=True)])
        v = parameters.declare(self, parameters.TRAJECTORY, self._on_set)
        self.m = parameters.manipulator(v, parameters.model_values(parameters.TRAJECTORY, v))
        parameters.check_reachable(self.m)
        self.plan = Plan(self.m)
        self.blend_time = v["blend_time"]
        self.rate = v["publish_rate"]
        self.points = max(2, math.ceil(v["preview_horizon"] * self.rate) + 1)
        self.names = topics.drive_names(self.m.driven_chain)
        kinematics, self.trajectory_id = identity(self.m)
        self.pipeline = messages.pipeline_frame(self.m.name, kinematics, self.trajectory_id,
                                                uuid.uuid4().hex[:12])
        self.peer_timeout = v["peer_timeout"]
        self.clock_heard = None          # monotonic time of the last /clock sample of a run
        self.clock_topic = self.resolve_topic_name(topics.CLOCK.name)  # after remapping
        # the gate topic's publisher last: a recorder that sees it has seen the other one
        self.cmd_pub, self.ref_pub = (
            self.create_publisher(messages.message_type(t), t.relative, qos.publisher(t))
            for t in (topics.ACTUATOR_COMMAND, topics.REFERENCE_POSE))
        self.changes_pub = self.create_publisher(
            messages.message_type(topics.TRAJECTORY_CHANGES), topics.TRAJECTORY_CHANGES.relative,
            qos.publisher(topics.TRAJECTORY_CHANGES))
        self._publish_changes()  # none yet: a controller drops what an earlier node changed
        # rewritten for every sample; in the base frame of the pipeline's namespace
        self.ref_cdr = cdr.PoseStamped(base_frame(self.get_namespace()))
        self.preview_cdr = cdr.JointTrajectory(self.names, self.pipeline, self.points)
        self.references = {}             # sample -> desired pose, computed with a preview
        self.next_reference = 0          # first sample whose reference pose is not yet sent
        self.preview_span = (0, -1)      # sample indices covered by the last preview
        self.asker = lookahead.Asker(self)
        self.subscribers = v["wait_for_subscribers"]
        self.simulation = SimulationStateWatch(self)  # .paused suspends peer timeouts
        self.gated = bool(self.subscribers)  # /clock is not followed before the first preview
        if not self.gated:
            self._send_preview(0)
        # Every /clock sample, in order (reliable, as published): rclpy's own time source
        # takes /clock best effort with depth 1, and a burst collapsed into its last sample
        # can hide a reset (t = 10 ms ... then 0 again, seen as 0 -> 0). The absolute name,
        # remapped as the time source's is.
        self.create_subscription(messages.message_type(topics.CLOCK), topics.CLOCK.name,
                                 self._on_clock, qos.subscriber(topics.CLOCK))

    def _on_clock(self, msg) -> None:
        if self.gated:  # a simulator's /clock 0 before the gate: its reference goes with 1
            return
        k = messages.sample_index(messages.to_ns(msg.clock), self.rate)
        self.clock_heard = time.monotonic()
        # The clock went back: a new simulation run (a simulator reset, or a new simulator).
        # Its preview is sent from k whatever the last one covered: the simulator dropped
        # what it held.
        restart = k < self.next_reference - 1
        if restart:
            self.next_reference = k
            self.references.clear()
        for j in range(self.next_reference, k + 1):
            p = self.references.pop(j, None)
            if p is None:  # not in a preview of the current plan
                p = self.plan.reference(j / self.rate).pos
            self.ref_pub.publish(self.ref_cdr.encode(messages.sample_ns(j, self.rate), *p))
        self.next_reference = max(self.next_reference, k + 1)
        first, last = self.preview_span
        if restart or k < first or k + self.points // 2 >= last:
            self._send_preview(k)

    def _send_preview(self, k0: int) -> None:
        """The preview from sample k0 (CDR bytes: built as a message, point by point, it cost
        ~5 ms); the desired poses of its samples are computed with it, in one vectorised
        call (one call per sample cost the node as much as its publish)."""
        ks = range(k0, k0 + self.points)
        times = [k / self.rate for k in ks]
        pos, vel, acc = self.plan.driving(times)
        self.references.update(zip(ks, self.plan.reference(times).pos.tolist()))
        t0 = messages.sample_ns(k0, self.rate)
        offsets = [messages.sample_ns(k, self.rate) - t0 for k in ks]
        self.cmd_pub.publish(self.preview_cdr.encode(t0, offsets, pos, vel, acc))
        self.preview_span = (k0, ks[-1])

    def _on_set(self, live: dict) -> str | None:
        """A live change: None if accepted, else the reason (nothing changes then)."""
        blend_time = live.pop("blend_time", self.blend_time)
        fields = {name: tuple(value) if name == "centre" else value
                  for name, value in live.items()}
        if fields:
            if len(self.plan.changes) >= messages.MAX_CHANGES:
                return (f"refused, the trajectory is unchanged: {messages.MAX_CHANGES} live "
                        "changes are the most this node takes")
            start = (self.preview_span[1] if self.preview_span[1] >= 0 else 0) / self.rate
            try:
                plan = self.plan.changed(start, blend_time, **fields)
                plan.check_reachable()
            except (ValueError, ParameterError, WorkspaceError) as exc:
                return f"refused, the trajectory is unchanged: {exc}"
            refused, checked = self._look_ahead(plan)
            if refused:
                return f"refused, the trajectory is unchanged: {refused}"
            change = plan.changes[-1]
            self.get_logger().info(
                f"trajectory change {', '.join(f'{k} = {v}' for k, v in live.items())}: "
                f"blend from t = {change.start:g} s over {blend_time:g} s ({checked})")
            self.plan = plan
            self.references.clear()  # computed along the former plan
            self._publish_changes()
        self.blend_time = blend_time
        return None

    def _look_ahead(self, plan: Plan) -> tuple[str | None, str]:
        """The simulator's look-ahead of plan from the last /clock sample heard (nodes/
        lookahead.py): (why it refuses or None, what was checked)."""
        first = max(self.next_reference - 1, 0)
        *drive, short = lookahead.samples(plan, first, self.rate)
        answer = self.asker.ask(lookahead.request(first, self.rate, self.pipeline, self.names,
                                                  *drive))
        if answer == lookahead.Asker.NO_SIMULATOR:
            return None, f"kinematic check only: no simulator serves {self.asker.name}"
        end = (first + len(drive[0]) - 1) / self.rate
        checked = f"integrated ahead by the simulator to t = {end:g} s" + (
            f", kinematically to t = {short:g} s" if short is not None else "")
        return answer, checked

    def _publish_changes(self) -> None:
        self.changes_pub.publish(messages.trajectory_changes(self.trajectory_id,
                                                             self.plan.changes))

    def run(self, stop: Stop, spinner: process.Spinner) -> None:
        """Publish the previews as sim time advances, until stop."""
        c = self.m.trajectory.centre_xy
        self.get_logger().info(
            f"{self.m.name}: circle R = {self.m.trajectory.radius:g} m about "
            f"({c[0]:g}, {c[1]:g}) m at {self.m.trajectory.frequency:g} Hz, phi_p = "
            f"{self.m.trajectory.orientation:g} rad; previews of {self.points} points")
        spinner.start()  # parameter services at once, also while the gate waits
        if self.gated:
            hint = (f"; the simulator waits for this node's first {self.cmd_pub.topic_name}: "
                    f"record {self.ref_pub.topic_name} too, or set wait_for_subscribers:=0")
            if not process.wait_for_subscribers(self, self.ref_pub, self.subscribers, stop,
                                                hint):
                return
            self._send_preview(0)
            self.gated = False  # the clock followed from here on, after the first preview
        while not stop.requested:
            spinner.check()
            self._check_clock()
            time.sleep(POLL)
        spinner.check()

    def _check_clock(self) -> None:
        """A run's /clock silent for peer_timeout: its simulator is gone. One that said
        "quitting" ended its run (at once: wait for the next, whose simulator may come
        before peer_timeout; an earlier run's silence once blamed it, exit 2), one that left
        the graph too; one still in it stalled or was killed. A paused simulation (its
        latched state says so) stops the clock by design."""
        if self.clock_heard is None:
            return
        t = self.get_clock().now().nanoseconds / messages.NS
        if self.simulation.ended:  # at once: a next simulator may come before peer_timeout
            self.get_logger().info(f"the simulator left at t = {t:g} s; waiting for the next "
                                   "run")
            self.clock_heard = None
            return
        if self.simulation.paused:
            self.clock_heard = time.monotonic()
        if not self.peer_timeout or time.monotonic() - self.clock_heard <= self.peer_timeout:
            return
        if self.count_publishers(self.clock_topic):
            raise PeerError(f"{self.clock_topic} silent for {self.peer_timeout:g} s "
                            f"(peer_timeout) at t = {t:g} s while its publisher is still "
                            "there: the simulator stalled or was killed")
        self.get_logger().info(f"the simulator left at t = {t:g} s; waiting for the next run")
        self.clock_heard = None

    def close(self) -> None:
        """Stop asking for look-ahead checks; destroy the node."""
        self.asker.close()
        self.destroy_node()


def main(args=None, stop=None) -> int:
    """Run the node (console script: nodes.start.trajectory, which makes stop first)."""
    return process.run(NAME, TrajectoryNode, args, stop)
