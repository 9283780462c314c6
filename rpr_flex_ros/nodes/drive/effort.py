"""The effort drive sources: the actuated joints take /rpr/effort_command (efforts by name).

The loop takes the commands itself between two samples (nodes.taker: no executor in the
command's path), into the source's inbox. free: paced by real_time_factor, the latest
command held, one older than effort_timeout (wall clock) drops the efforts to zero with one
warning. lockstep: the state at t_k is published (the controller's inputs first), the command
stamped t_k awaited and held over [t_k, t_k+1], so the run is the offline closed loop
(control.loop) message for message. The state at t = 0 lies on the built-in reference; the
efforts are zero until a command comes.
"""
from __future__ import annotations

import time

import numpy as np

from ... import topics
from ...control.command import effort_vector
from ...errors import ParameterError, PeerError
from .. import messages, qos
from ..stop import POLL
from ..taker import Taker
from ..waiting import NOTICE, polled, wait
from .source import Command, DriveSource, Halted

CONTROLLER_INPUTS = (topics.JOINT_STATES, topics.TIP_DEFLECTION)  # what a controller reads
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's node name of an endpoint not yet discovered whole
NOT_NAMED = "a node not yet named"  # a command publisher whose node the graph has not named
NAME_WAIT = 2.0     # s for the graph to learn the node of a command publisher it has seen


def publisher_nodes(node, topic: str) -> list[str]:
    """The nodes (namespace/name, sorted) that publish topic; a publisher the graph has seen
    before its node is waited for up to NAME_WAIT s, then counted as "a node not yet named"
    (one each)."""
    deadline = time.monotonic() + NAME_WAIT
    while True:  # a publisher seen before its node: wait for the name (one for each)
        infos = node.get_publishers_info_by_topic(topic)
        unknown = sum(i.node_name == UNKNOWN_NODE for i in infos)
        if not unknown or time.monotonic() > deadline:
            break
        time.sleep(POLL)
    return sorted({_node_name(i) for i in infos
                   if i.node_name != UNKNOWN_NODE}) + [NOT_NAMED] * unknown


class Inbox:
    """Effort commands taken by the loop. Lockstep: by stamp, only the one for the sample
    last published (`awaited`, set before it goes out) accepted, the first one (a second
    answer to a sample is refused, so the run never depends on which came last); free: the
    latest one with its wall-clock arrival (read by the diagnostics timer too: one tuple,
    swapped whole)."""

    def __init__(self, lockstep: bool) -> None:
        self.lockstep = lockstep
        self.by_stamp: dict[int, np.ndarray] = {}
        self.awaited = 0         # lockstep: the stamp of the last sample published
        self.leftover = None     # lockstep: the sample left unanswered by a reset
        self.taken = None        # lockstep: the stamp of the last command taken
        self.latest = None       # (stamp ns, efforts, time.monotonic() of arrival)
        self.stale = False       # free: the efforts are zero since the last warning

    def put(self, t_ns: int, u: np.ndarray, arrival: float) -> None:
        """Take a checked command (arrival: its time.monotonic()); ParameterError for a
        lockstep stamp in the past or the future, or a second one for a sample. The
        controller's answer to the last sample before a reset, late, is dropped without a
        word."""
        if self.lockstep:
            if t_ns == self.leftover and t_ns > self.awaited:
                self.leftover = None
                return
            if t_ns == self.awaited and (t_ns in self.by_stamp or t_ns == self.taken):
                raise ParameterError(
                    f"a second effort command stamped t = {t_ns / messages.NS:g} s: the "
                    "first one is kept (one answer per sample)")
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
        self.awaited, self.taken = 0, None
        self.by_stamp.clear()
        self.latest, self.stale = None, False

    def take(self, t_ns: int):
        """The command stamped t_ns (removed, with every older one), or None."""
        u = self.by_stamp.pop(t_ns, None)
        for old in [s for s in self.by_stamp if s < t_ns]:
            del self.by_stamp[old]
        if u is not None:
            self.taken = t_ns
        return u


class EffortSource(DriveSource):
    """What both effort sources share: the command subscription, its inbox, the refusals."""

    lockstep = False

    def __init__(self, node) -> None:
        self.node, self.m = node, node.m
        self.rate, self.peer_timeout = node.rate, node.peer_timeout
        self.inbox = Inbox(self.lockstep)
        self.refusal = None  # the last command refused, for the timeout's line
        topic = topics.EFFORT_COMMAND
        self.commands = Taker(node, messages.message_type(topic), topic.relative,
                              qos.subscriber(topic), topic.max_bytes, self._oversized)

    def describe(self) -> str:
        """The source in the node's start-up line: the actuated joints and the sync."""
        sync = "lockstep" if self.lockstep else "free"
        return f"efforts on {', '.join(self.m.actuated)} ({sync})"

    def restart(self, reset: bool) -> None:
        """The run (re)starts at t = 0: no command of the run before is held or awaited."""
        self.inbox.restart(reset)  # no command of the run before is held or awaited

    def idle(self) -> None:
        """Paused: commands are taken (a flood is bounded where it is received)."""
        self._receive(0.0)

    def close(self) -> None:
        """The command subscription goes."""
        self.commands.destroy()

    def diagnostics(self) -> dict[str, str]:
        """Wall time since the last effort command arrived."""
        latest = self.inbox.latest
        return {"command_age_s": f"{time.monotonic() - latest[2]:.3f}" if latest
                else "none yet"}

    def _oversized(self, size: int) -> None:
        self.refusal = (f"a message of {size} bytes, more than the {self.commands.max_bytes} "
                        "an effort command may have")
        self.node.get_logger().error(f"ignoring {self.commands.topic_name}: {self.refusal}",
                                     throttle_duration_sec=NOTICE)

    def _receive(self, timeout: float) -> None:
        """Every effort command waiting (after waiting up to timeout s for one) into the
        inbox; a bad one is refused with a line."""
        for msg, arrival in self.commands.take(timeout):
            try:
                self.inbox.put(messages.to_ns(msg.header.stamp),
                               effort_vector(self.m, msg.name, msg.effort), arrival)
            except ParameterError as exc:
                self.refusal = str(exc)
                self.node.get_logger().error(f"ignoring {self.commands.topic_name}: {exc}",
                                             throttle_duration_sec=NOTICE)


class Free(EffortSource):
    """sync free: paced by real_time_factor, the latest command held (zeros once stale)."""
    def __init__(self, node, effort_timeout: float) -> None:
        super().__init__(node)
        self.effort_timeout = effort_timeout

    def command(self, k: int, halted: Halted) -> Command:
        """The latest command, or zeros once it is older than effort_timeout."""
        self._receive(0.0)
        latest = self.inbox.latest
        fresh = latest is not None and time.monotonic() - latest[2] <= self.effort_timeout
        if not fresh and not self.inbox.stale:
            t = messages.sample_ns(k, self.rate) / messages.NS
            self.node.get_logger().warning(
                f"no {self.commands.topic_name} within effort_timeout = "
                f"{self.effort_timeout:g} s at t = {t:g} s: efforts zero")
        self.inbox.stale = not fresh
        return Command(effort=latest[1] if fresh else np.zeros(len(self.m.actuated)))


class Lockstep(EffortSource):
    """sync lockstep: t_k published, the command stamped t_k awaited, then [t_k, t_k+1].
    The controller is the one node publishing the command topic once the run starts; when
    the graph no longer has it (a clean exit at once; a kill, or a stop past the DDS lease,
    when its lease ends) the run ends with one line naming it, whatever peer_timeout: the
    state it missed is never sent again."""

    lockstep = True
    controller: str | None = None  # the controller's node, once named

    def wait_for_peers(self, stop) -> bool:
        """Until a node publishes /rpr/effort_command and every state topic it reads has it
        matched (writer side), so it hears t = 0; False if a stop came first. A hint every
        NOTICE s; PeerError after peer_timeout."""
        node = self.node
        command, joints = self.commands.topic_name, node.pub[topics.JOINT_STATES].topic_name

        def ready() -> bool:
            nodes = {i.node_name for i in node.get_publishers_info_by_topic(command)}
            matched = bool(nodes) and UNKNOWN_NODE not in nodes and nodes <= {
                i.node_name for i in node.get_subscriptions_info_by_topic(joints)}
            for topic in CONTROLLER_INPUTS:  # every reader matched, so it hears t = 0
                pub = node.pub[topic]
                matched &= pub.get_subscription_count() >= node.count_subscribers(
                    pub.topic_name)
            return matched

        return wait(polled(ready), lambda: stop.requested, node.get_logger().info,
                    lambda _again: f"lockstep: waiting for a controller (a publisher of "
                                   f"{command} reading {joints})",
                    timeout=self.peer_timeout,
                    expired=lambda: f"lockstep: no controller within peer_timeout = "
                                    f"{self.peer_timeout:g} s: nothing publishes {command}"
                    ) is not None

    def check_peers(self) -> None:
        """PeerError when more than one node publishes the command topic: each would answer
        every sample, and which answer the loop integrated would be chance."""
        topic = self.commands.topic_name
        nodes = publisher_nodes(self.node, topic)
        if len(nodes) == 1 and nodes[0] != NOT_NAMED:
            self.controller = nodes[0]
        if len(nodes) > 1:
            raise PeerError(f"lockstep: {len(nodes)} nodes publish {topic} "
                            f"({', '.join(nodes)}): one controller per loop (a loop of its "
                            "own: -r __ns:=/NAME)")

    def observe(self, t_ns: int, res) -> None:
        """Awaited from now on, before the sample goes out: a controller may answer before
        command() starts waiting (set there only, its answer was refused as "in the future"
        and the run hung)."""
        self.inbox.awaited = t_ns

    def command(self, k: int, halted: Halted) -> Command | None:
        """The command stamped t_k, waited for; PeerError after peer_timeout."""
        t_ns = messages.sample_ns(k, self.rate)
        name = self.commands.topic_name

        def attempt(timeout: float):
            self._receive(timeout)
            return self.inbox.take(t_ns)

        def expired() -> str:
            refused = f" (last refused: {self.refusal})" if self.refusal else ""
            return (f"no valid {name} for t = {t_ns / messages.NS:g} s within peer_timeout = "
                    f"{self.peer_timeout:g} s{refused}")

        def gone() -> str | None:
            if self.controller is None or self.controller in {
                    _node_name(i) for i in self.node.get_publishers_info_by_topic(name)}:
                return None
            return (f"lockstep: the controller {self.controller} left the graph before "
                    f"answering t = {t_ns / messages.NS:g} s (it exited, or its DDS lease "
                    f"ended: killed or stopped); the state it missed is not sent again")

        u = wait(attempt, halted, self.node.get_logger().info,
                 lambda _again: f"waiting for {name} stamped t = {t_ns / messages.NS:g} s "
                                "(is a controller running?)",
                 hint_at_once=False, timeout=self.peer_timeout, expired=expired, gone=gone)
        return None if u is None else Command(effort=u)


def _node_name(info) -> str:
    """The fully qualified node name of a graph endpoint's info."""
    return f"{info.node_namespace.rstrip('/')}/{info.node_name}"
