"""simulator_node: steps the model's flexible n-RPR DAE and publishes the state topics.

Sample k is computed at t_k = k / publish_rate, from the drive of /rpr/actuator_command
(reference_source=topic: waits while the preview does not reach t_k) or from the built-in
reference, so the result never depends on message timing. Publishing is paced to
real_time_factor (or as fast as the model runs). real_time_factor and marker_rate are live
(`ros2 param set`): they change what the wall clock sees, never a sample's values. The node
holds no physics.

Play, pause, step and reset come through the simulation services (sim_services; the loop
takes them between two samples, control.Control); the state is latched on
/rpr/simulation_state and the node's health is on /diagnostics once a second. While paused
nothing is integrated and /clock stands still. A reset starts again from the initial
state at t = 0: every topic's stamps, /clock included, go back to 0 (a backward clock
jump marks the restart for subscribers and in bags).

actuation = effort: no drive; the actuated joints take /rpr/effort_command (efforts by
name), which the loop takes itself between two samples (nodes.taker: no executor in the
command's path). sync = lockstep: the state at t_k is published (the controller's inputs
first), the command stamped t_k awaited and held over [t_k, t_k+1], so the run is the
offline closed loop (control.loop) message for message; sync = free: paced by
real_time_factor, the latest command held, one older than effort_timeout (wall clock) drops
the efforts to zero with one warning.
"""
from __future__ import annotations

import dataclasses
import functools
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node

from .. import topics
from ..control.command import effort_vector
from ..errors import IntegrationError, ParameterError, PeerError
from ..model.kinematics import Layout, deformed_links, platform_corners, tip_deflections
from ..model.solver import Result, Simulation
from . import control as ctl
from . import diagnostics, messages, parameters, process, qos, sim_services
from .pacing import Pacer
from .preview import Preview, identity
from .stop import POLL, Stop
from .taker import Taker

NAME = "simulator_node"
SERVICE_THREADS = 8  # callbacks at once: blocking requests must leave the preview its thread
CONTROLLER_INPUTS = (topics.JOINT_STATES, topics.TIP_DEFLECTION)  # what a controller reads
LATE_CHECK = 50     # samples between two looks for subscribers that joined after t = 0
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's node name of an endpoint not yet discovered whole
NAME_WAIT = 2.0     # s for the graph to learn the node of a command publisher it has seen


class SimulatorNode(Node):
    # service callbacks block until the loop has done their request (sim_services); a
    # wait-set executor, so that it leaves the effort commands to the loop (nodes.taker)
    executor_class = functools.partial(MultiThreadedExecutor, num_threads=SERVICE_THREADS)

    def __init__(self) -> None:
        super().__init__(NAME)
        self.created = time.monotonic()
        v = parameters.declare(self, parameters.SIMULATOR, self._on_set)
        m = parameters.manipulator(v, parameters.model_values(parameters.SIMULATOR, v))
        # the node's actuation parameter overrides the file's mode
        self.m = m.replace(actuation=dataclasses.replace(m.actuation, mode=v["actuation"]))
        self.sync, self.effort_timeout = v["sync"], v["effort_timeout"]
        self.rate = v["publish_rate"]
        self.pacer = Pacer(self.rate, v["real_time_factor"])
        self.last_k = round(v["duration"] * self.rate) if v["duration"] > 0 else None
        if self.last_k == 0:
            raise ParameterError(f"parameter duration = {v['duration']} s holds no sample at "
                                 f"publish_rate = {self.rate:g} Hz")
        self._on_set({"marker_rate": v["marker_rate"]})
        self.subscribers, self.peer_timeout = v["wait_for_subscribers"], v["peer_timeout"]
        self.source = v["reference_source"]
        if self.source == "internal" or self.m.effort_mode:
            parameters.check_reachable(self.m)
        m = self.m
        names = {topics.JOINT_STATES: topics.joint_names(m.n),
                 topics.MODAL_STATES: topics.modal_names(m.n, m.r),
                 topics.TIP_DEFLECTION: topics.link_names(m.n)}
        self.pub = {t: self.create_publisher(messages.message_type(t), t.relative,
                                             qos.publisher(t))
                    for t in topics.SIMULATOR_TOPICS}
        self.msg = {t: messages.new(t, names.get(t, ())) for t in topics.SIMULATOR_TOPICS
                    if t is not topics.MARKERS}  # refilled for every sample
        self.marker_msg = None  # made from the first marker sample, then refilled
        lay = Layout(m.n, m.r)  # where each published joint sits in X, found once
        self.joints = np.array(messages.joint_indices(lay))
        self.modal = slice(lay.eta(0).start, lay.size)
        self.preview = Preview()
        if m.effort_mode:
            self.inbox = Inbox(lockstep=self.sync == "lockstep")
            self.refusal = None  # the last command refused, for the timeout's line
            self.effort_slots = [topics.joint_names(m.n).index(j) for j in m.actuated]
            self.commands = Taker(self, messages.message_type(topics.EFFORT_COMMAND),
                                  topics.EFFORT_COMMAND.relative,
                                  qos.subscriber(topics.EFFORT_COMMAND))
        elif self.source == "topic":
            self.drive_names = topics.drive_names(m.driven_chain)
            self.kinematics = identity(m)[0]
            self.followed = None    # the source (trajectory node) of the first preview taken
            self.refused = set()    # identities refused (one error line each)
            self.command_sub = self.create_subscription(
                messages.message_type(topics.ACTUATOR_COMMAND), topics.ACTUATOR_COMMAND.relative,
                self._on_command, qos.subscriber(topics.ACTUATOR_COMMAND))
        self.state_pub, self.diag_pub = (
            self.create_publisher(messages.message_type(t), t.relative, qos.publisher(t))
            for t in (topics.SIMULATION_STATE, topics.DIAGNOSTICS))
        self.monitor = diagnostics.Monitor(NAME, self.pacer.rtf)
        self.control = ctl.Control(v["start_paused"], self._on_state)
        self.service_set = sim_services.serve(self, self.control)
        self.create_timer(diagnostics.PERIOD, self._diagnose,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_state(self, state: int) -> None:
        self.state_pub.publish(messages.message_type(topics.SIMULATION_STATE)(data=state))
        self.monitor.rebase()
        self.get_logger().info(f"simulation {ctl.NAMES[state]}")

    def _diagnose(self) -> None:
        extra = {}
        if self.m.effort_mode:  # wall time since the last effort command arrived
            latest = self.inbox.latest
            extra["command_age_s"] = (f"{time.monotonic() - latest[2]:.3f}" if latest
                                      else "none yet")
        self.diag_pub.publish(self.monitor.status(self.control.state,
                                                  self.get_clock().now().to_msg(), extra))

    def fault(self, message: str) -> None:
        """Called by process.run on an error before exit: ERROR on /diagnostics."""
        self.diag_pub.publish(self.monitor.fault(message, self.get_clock().now().to_msg()))

    def _on_command(self, msg) -> None:
        if list(msg.joint_names) != self.drive_names:
            self.get_logger().error(f"ignoring {topics.ACTUATOR_COMMAND.name} for joints "
                                    f"{list(msg.joint_names)}, expected {self.drive_names}",
                                    throttle_duration_sec=process.NOTICE)
            return
        if not self._accepted(msg.header.frame_id):
            return
        self.preview.add(*messages.command_samples(msg))

    def _on_set(self, live: dict) -> None:
        """Live parameters (ranges already checked by their descriptors): always accepted;
        step_count is read when ~/step is called (sim_services)."""
        if "real_time_factor" in live:
            self.pacer.rtf = self.monitor.target = live["real_time_factor"]
            self.monitor.rebase()  # a window at the old target is no real-time miss
        if "marker_rate" in live:
            rate = live["marker_rate"]
            self.marker_every = max(1, round(self.rate / rate)) if rate > 0 else 0
        return None

    def _receive(self, timeout: float) -> None:
        """Every effort command waiting (after waiting up to timeout s for one) into the
        inbox; a bad one is refused with a line."""
        for msg, arrival in self.commands.take(timeout):
            try:
                self.inbox.put(messages.to_ns(msg.header.stamp),
                               effort_vector(self.m, msg.name, msg.effort), arrival)
            except ParameterError as exc:
                self.refusal = str(exc)
                self.get_logger().error(f"ignoring {self.commands.topic_name}: {exc}",
                                        throttle_duration_sec=process.NOTICE)

    def _accepted(self, frame_id: str) -> bool:
        """A preview of this pipeline: computed for this manipulator's kinematics, by the
        one trajectory node followed since the first preview; any other is refused, logged
        once."""
        name = self.command_sub.topic_name
        kinematics, source = messages.pipeline_identity(frame_id)
        if kinematics == self.kinematics and self.followed in (None, source):
            self.followed = source
            return True
        if frame_id not in self.refused:
            self.refused.add(frame_id)
            why = (f"for another manipulator ({frame_id!r}; this one is {self.m.name}, "
                   f"kinematics {self.kinematics})" if kinematics != self.kinematics else
                   f"from a second trajectory publisher ({frame_id!r}; following source "
                   f"{self.followed})")
            self.get_logger().error(f"refusing {name} {why}: give each pipeline its own "
                                    "namespace (-r __ns:=/NAME)")
        return False

    # ------------------------------------------------------------------ main loop

    def run(self, stop: Stop, spinner: process.Spinner) -> None:
        m = self.m
        spinner.start()
        self.get_logger().info(
            f"{m.name}: n = {m.n}, r = {m.r}, {self.rate:g} Hz, real-time factor "
            f"{self.pacer.rtf:g}, reference {self.source}, "
            + (f"until t = {self.last_k / self.rate:g} s" if self.last_k else "until stopped")
            + f"; {ctl.NAMES[self.control.state]}, services: {self.service_set}")
        try:
            self._loop(stop, spinner)
        finally:
            self.control.end()

    def _loop(self, stop: Stop, spinner: process.Spinner) -> None:
        m = self.m
        if not process.wait_for_subscribers(self, self.pub[topics.PLATFORM_POSE],
                                            self.subscribers, stop):
            return
        if m.effort_mode and self.sync == "lockstep" and not self._wait_for_controller(stop):
            return
        process.settle_discovery(self, list(self.pub.values()), self.created, stop)
        lockstep = m.effort_mode and self.sync == "lockstep"
        if lockstep:
            self._check_one_controller()
        if self.source == "topic" and not m.effort_mode:
            # /clock at t = 0 first, once the trajectory node listens: one left at a later time
            # by an earlier run sees the clock go back and sends the preview from t = 0 again.
            # A latched preview from t = 0 without a /clock listener (a replayed bag) will do.
            if not process.wait_for_subscribers(self, self.pub[topics.CLOCK], 1, stop,
                                                enough=lambda: self.preview.covers(0)):
                return
        wall_start = time.monotonic()
        sim, k = self._start(stop, reset=False), 0
        if sim is None:
            return
        self.get_logger().info("publishing from t = 0")
        matched = {t: p.get_subscription_count() for t, p in self.pub.items()}
        while self.last_k is None or k < self.last_k:
            spinner.check()
            todo, paced = self.control.take(lambda: stop.requested)
            if todo is None:
                break
            if todo == ctl.RESET:
                sim, k = self._start(stop, reset=k > 0), 0
                self.pacer.release()
                self.control.restarted()
                if sim is None:
                    break
                self.get_logger().info("reset: publishing from t = 0 again")
                continue
            if m.effort_mode:
                effort = self._effort(k, stop)
                if effort is None and not stop.requested:
                    continue  # a reset or quit came while waiting for the command
            else:
                drive = self._drive(k + 1, stop)
            if stop.requested:
                break
            k += 1
            cpu = time.thread_time()
            res = (sim.advance(k / self.rate, effort=effort) if m.effort_mode
                   else sim.advance(k / self.rate, drive))
            cpu = time.thread_time() - cpu
            if paced:
                self.pacer.wait(k, stop)
            else:
                self.pacer.release()
            self._publish(k, res, cpu)
            self.control.advanced()
            if k % LATE_CHECK == 0:
                self._report_late_subscribers(k, matched)
                if lockstep:
                    self._check_one_controller()
        wall = time.monotonic() - wall_start
        self.get_logger().info(
            f"stopped at t = {k / self.rate:g} s after {k + 1} samples in {wall:.3f} s wall: "
            f"real-time factor {k / self.rate / wall if wall > 0 else float('inf'):.3f}")
        # The run is over: once its last tick is delivered, /clock's publisher leaves the
        # graph at once, so a trajectory node tells this end from a stall (peer_timeout)
        # however long the other topics take to be acknowledged.
        self.control.end()  # latched "quitting" first: peers tell this end from a stall
        clock = self.pub.pop(topics.CLOCK)
        clock.wait_for_all_acked(process.ACK_TIMEOUT)
        self.destroy_publisher(clock)

    def _report_late_subscribers(self, k: int, matched: dict) -> None:
        """A subscriber that matched after t = 0 missed the samples before: say so (the
        subscriber itself cannot tell a late start from a run that began late)."""
        for topic, pub in self.pub.items():
            now = pub.get_subscription_count()
            if now > matched[topic]:
                self.get_logger().warning(
                    f"{now - matched[topic]} subscriber(s) of {pub.topic_name} joined between "
                    f"t = {(k - LATE_CHECK) / self.rate:g} and {k / self.rate:g} s and missed "
                    "the samples before (wait_for_subscribers makes a run wait for them)")
            matched[topic] = now

    def _start(self, stop: Stop, reset: bool):
        """Sample 0 from the initial state (the first start and every reset); None if a
        stop came first. Topic runs publish /clock 0 before waiting for the drive at t = 0.
        A reset from t > 0 takes back the preview held at the first start: the trajectory
        node sends the next ones once it sees the clock go back, which it may see late. Effort runs have no drive:
        the state at t = 0 lies on the built-in reference, the efforts are zero until a
        command comes (lockstep: the one stamped 0; the controller's late answer to the
        last sample before a reset is dropped without a line)."""
        effort = self.m.effort_mode
        if effort:  # no command of the run before is held or awaited
            self.inbox.restart(reset)
        if self.source == "topic" and not effort:
            if reset:
                self.preview.restore(self.first_preview)
            self.pub[topics.CLOCK].publish(messages.set_clock(self.msg[topics.CLOCK], 0))
        drive = None if effort else self._drive(0, stop)
        if stop.requested:
            return None
        if not reset:
            self.first_preview = self.preview.snapshot()
        sim = Simulation(self.m, drive0=drive)
        self._publish(0, sim.current(), None)
        return sim

    def _drive(self, k: int, stop):
        """(pos, vel, acc) of the moving constraints at t_k: None = built-in reference."""
        if self.source == "internal":
            return None
        t_ns = messages.sample_ns(k, self.rate)
        sample, polls = self.preview.wait(t_ns, 0.0), 0
        silent_since = time.monotonic()
        while sample is None and not stop.requested:
            span = self.preview.span_ns()
            have = (f"have {span[0] / messages.NS:g}..{span[1] / messages.NS:g} s"
                    if span else "none yet")
            if (k == 0 and polls == 0) or (polls and polls % round(process.NOTICE / POLL) == 0):
                self.get_logger().info(f"waiting for {self.command_sub.topic_name} to reach "
                                       f"t = {t_ns / messages.NS:g} s ({have})")
            # before t = 0 only a trajectory node that is there and sends nothing is silent
            if k == 0 and not self.command_sub.get_publisher_count():
                silent_since = time.monotonic()
            if self.peer_timeout and time.monotonic() - silent_since > self.peer_timeout:
                raise PeerError(
                    f"{self.command_sub.topic_name} silent for {self.peer_timeout:g} s "
                    f"(peer_timeout): nothing reached t = {t_ns / messages.NS:g} s ({have}); "
                    "the trajectory node died or waits for subscribers of "
                    f"{topics.REFERENCE_POSE.name} (wait_for_subscribers)")
            sample, polls = self.preview.wait(t_ns, POLL), polls + 1
        self.preview.discard_before(t_ns)
        return sample

    def _wait_for_controller(self, stop) -> bool:
        """Lockstep: until a node publishes /rpr/effort_command and every state topic it
        reads has it matched (writer side), so it hears t = 0; False if a stop came first.
        A hint every NOTICE s; PeerError after peer_timeout."""
        hints = Hints()
        command, joints = self.commands.topic_name, self.pub[topics.JOINT_STATES].topic_name
        while not stop.requested:
            nodes = {i.node_name for i in self.get_publishers_info_by_topic(command)}
            ready = bool(nodes) and UNKNOWN_NODE not in nodes and nodes <= {
                i.node_name for i in self.get_subscriptions_info_by_topic(joints)}
            for topic in CONTROLLER_INPUTS:  # every reader matched, so it hears t = 0
                pub = self.pub[topic]
                ready &= pub.get_subscription_count() >= self.count_subscribers(pub.topic_name)
            if ready:
                return True
            if hints.due():
                self.get_logger().info(f"lockstep: waiting for a controller (a publisher of "
                                       f"{command} reading {joints})")
            if hints.expired(self.peer_timeout):
                raise PeerError(f"lockstep: no controller within peer_timeout = "
                                f"{self.peer_timeout:g} s: nothing publishes {command}")
            time.sleep(POLL)
        return False

    def _check_one_controller(self) -> None:
        """Lockstep: PeerError when more than one node publishes the command topic: each
        would answer every sample, and which answer the loop integrated would be chance."""
        topic = self.commands.topic_name
        deadline = time.monotonic() + NAME_WAIT
        while True:  # a publisher seen before its node: wait for the name (one for each)
            infos = self.get_publishers_info_by_topic(topic)
            unknown = sum(i.node_name == UNKNOWN_NODE for i in infos)
            if not unknown or time.monotonic() > deadline:
                break
            time.sleep(POLL)
        nodes = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos
                        if i.node_name != UNKNOWN_NODE}) + ["a node not yet named"] * unknown
        if len(nodes) > 1:
            raise PeerError(f"lockstep: {len(nodes)} nodes publish {topic} "
                            f"({', '.join(nodes)}): one controller per loop (a loop of its "
                            "own: -r __ns:=/NAME)")

    def _effort(self, k: int, stop):
        """The efforts to hold over [t_k, t_k+1]: lockstep, the command stamped t_k (waited
        for); free, the latest one, or zeros once it is older than effort_timeout."""
        t_ns = messages.sample_ns(k, self.rate)
        if self.sync == "free":
            self._receive(0.0)
            latest = self.inbox.latest
            fresh = latest is not None and time.monotonic() - latest[2] <= self.effort_timeout
            if not fresh and not self.inbox.stale:
                self.get_logger().warning(
                    f"no {self.commands.topic_name} within effort_timeout = "
                    f"{self.effort_timeout:g} s at t = {t_ns / messages.NS:g} s: efforts zero")
            self.inbox.stale = not fresh
            return latest[1] if fresh else np.zeros(len(self.m.actuated))
        hints = Hints(first=False)
        while not stop.requested and not self.control.interrupted:
            self._receive(POLL)
            u = self.inbox.take(t_ns)
            if u is not None:
                return u
            if hints.due():
                self.get_logger().info(f"waiting for {self.commands.topic_name} stamped "
                                       f"t = {t_ns / messages.NS:g} s (is a controller running?)")
            if hints.expired(self.peer_timeout):
                refused = f" (last refused: {self.refusal})" if self.refusal else ""
                raise PeerError(f"no valid {self.commands.topic_name} for t = "
                                f"{t_ns / messages.NS:g} s within peer_timeout = "
                                f"{self.peer_timeout:g} s{refused}")
        return None

    def _publish(self, k: int, res: Result, cpu: float | None) -> None:
        """Sample k on every state topic; cpu: integrator CPU time (s) of its step, None at
        a start."""
        x, xd, act = res.x[0], res.xd[0], res.actuator[0]
        if not np.isfinite(x.sum() + xd.sum() + act.sum()):  # a NaN or inf anywhere
            raise IntegrationError(f"non-finite state at t = {k / self.rate:g} s; nothing "
                                   "published for it")
        m, pub, msg, joints, modal = self.m, self.pub, self.msg, self.joints, self.modal
        t_ns = messages.sample_ns(k, self.rate)
        effort = np.zeros(len(joints))
        if m.effort_mode:  # the applied (saturated) efforts
            effort[self.effort_slots] = act
            # awaited from now on, before the sample goes out: a controller may answer before
            # _effort starts waiting (set there only, its answer was refused as "in the
            # future" and the run hung)
            self.inbox.awaited = t_ns
        else:  # force on rho_d (N), torque on theta_d (N m), torque holding phi_p (N m)
            d = m.driven_chain - 1
            effort[d], effort[m.n + d], effort[-1] = act
        tip, tip_rate = tip_deflections(m, np.stack([x, xd]))  # Result.tip_*, in one call
        # a lockstep controller's inputs first: it computes while the rest goes out
        for topic, *values in (
                (topics.JOINT_STATES, x[joints], xd[joints], effort),
                (topics.TIP_DEFLECTION, tip, tip_rate),
                (topics.MODAL_STATES, x[modal], xd[modal])):
            pub[topic].publish(messages.set_joint_state(msg[topic], t_ns, *values))
        if k or self.source == "internal" or m.effort_mode:  # topic runs sent clock 0 first
            pub[topics.CLOCK].publish(messages.set_clock(msg[topics.CLOCK], t_ns))
        self.monitor.sample(k / self.rate, float(res.residual[0]), cpu)
        pub[topics.PLATFORM_POSE].publish(messages.set_pose(msg[topics.PLATFORM_POSE], t_ns,
                                                            *res.pose[0]))
        if self.marker_every and k % self.marker_every == 0:
            links, corners = deformed_links(m, x), platform_corners(m, x)
            if self.marker_msg is None:
                self.marker_msg = messages.markers(links, corners)
            pub[topics.MARKERS].publish(messages.set_markers(self.marker_msg, t_ns, links,
                                                             corners))

    def close(self) -> None:
        self.destroy_node()


class Inbox:
    """Effort commands taken by the loop. Lockstep: by stamp, only the one for the sample
    last published (`awaited`, set before it goes out) accepted; free: the latest one with
    its wall-clock arrival (read by the diagnostics timer too: one tuple, swapped whole)."""

    def __init__(self, lockstep: bool) -> None:
        self.lockstep = lockstep
        self.by_stamp: dict[int, np.ndarray] = {}
        self.awaited = 0         # lockstep: the stamp of the last sample published
        self.leftover = None     # lockstep: the sample left unanswered by a reset
        self.latest = None       # (stamp ns, efforts, time.monotonic() of arrival)
        self.stale = False       # free: the efforts are zero since the last warning

    def put(self, t_ns: int, u: np.ndarray, arrival: float) -> None:
        """Take a checked command (arrival: its time.monotonic()); ParameterError for a
        lockstep stamp in the past or the future. The controller's answer to the last
        sample before a reset, late, is dropped without a word."""
        if self.lockstep:
            if t_ns == self.leftover and t_ns > self.awaited:
                self.leftover = None
                return
            if t_ns != self.awaited:
                when = "past" if t_ns < self.awaited else "future"
                raise ParameterError(
                    f"effort command stamped t = {t_ns / messages.NS:g} s is in the "
                    f"{when}: awaiting t = {self.awaited / messages.NS:g} s")
            self.by_stamp[t_ns] = u
        self.latest = (t_ns, u, arrival)

    def restart(self, reset: bool) -> None:
        """A start or a reset: nothing held or awaited (zero efforts until a command comes,
        lockstep: the one stamped 0); a late answer to the sample before is dropped."""
        self.leftover = self.awaited if reset else None
        self.awaited = 0
        self.by_stamp.clear()
        self.latest, self.stale = None, False

    def take(self, t_ns: int):
        """The command stamped t_ns (removed, with every older one), or None."""
        u = self.by_stamp.pop(t_ns, None)
        for old in [s for s in self.by_stamp if s < t_ns]:
            del self.by_stamp[old]
        return u


class Hints:
    """Wall-clock schedule of a wait: a hint due every NOTICE s (first: at once), and
    whether the wait has outlasted a timeout (0 = never)."""

    def __init__(self, first: bool = True) -> None:
        self.start = time.monotonic()
        self.next = 0.0 if first else process.NOTICE

    def due(self) -> bool:
        waited = time.monotonic() - self.start
        if waited < self.next:
            return False
        self.next = (waited // process.NOTICE + 1) * process.NOTICE
        return True

    def expired(self, timeout: float) -> bool:
        return timeout > 0 and time.monotonic() - self.start > timeout


def main(args=None, stop=None) -> int:
    """Run the node (console script: nodes.start.simulator, which makes stop first)."""
    return process.run(NAME, SimulatorNode, args, stop)
