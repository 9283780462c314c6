"""recorder_node: raw (CDR) subscriptions to a topic list, written to one MCAP bag per run.

Each topic is subscribed once it has a publisher, with the type and a QoS adapted to the
publishers' offers (as rosbag2 does), and registered in the bag with those offers, in the
order of the topic list. The gate topic (/rpr/platform_pose) is subscribed last, once every
other recorded topic has a matched publisher: a simulator started with wait_for_subscribers
>= 1 then begins only when nothing can be missed. The trajectory node's publisher is matched
separately (a reader that sees a writer is not yet known to it): that node waits for its own
gate, /rpr/reference_pose, listed after /rpr/actuator_command. SIGINT/SIGTERM finish the
bag; a SIGKILL loses at most 1.5 flush_period.
"""
from __future__ import annotations

import dataclasses
import sys
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .. import schema, topics
from ..bag.writer import (COMPRESSION, CONTROL_RECORD, PACKAGE_RECORD, BagWriter,
                          control_metadata, package_metadata, qos_yaml)
from ..control import IN_PROCESS
from ..control.loading import gains_record
from ..errors import ControllerError, ParameterError, RprFlexError
from . import claim, parameters, process
from .messages import message_class
from .parameters import Spec
NAME = "recorder_node"
GATE_POLL = 0.05  # s
# A peer's topics (not the simulator's own), each with the topic a node that needs the peer
# listens to: the trajectory node publishes both of its topics, the simulator subscribes to
# its preview (reference_source topic); a controller's efforts, in effort mode.
PEER_TOPICS = {topics.ACTUATOR_COMMAND: topics.ACTUATOR_COMMAND,
               topics.REFERENCE_POSE: topics.ACTUATOR_COMMAND,
               topics.EFFORT_COMMAND: topics.EFFORT_COMMAND}


def qos_dict(qos) -> dict:
    """Plain dict of an rclpy QoSProfile, as bag.writer.qos_yaml takes it."""
    return {"history": qos.history.name.lower(), "depth": qos.depth,
            "reliability": qos.reliability.name.lower(),
            "durability": qos.durability.name.lower(),
            "deadline_ns": qos.deadline.nanoseconds, "lifespan_ns": qos.lifespan.nanoseconds,
            "liveliness": qos.liveliness.name.lower(),
            "liveliness_lease_duration_ns": qos.liveliness_lease_duration.nanoseconds,
            "avoid_ros_namespace_conventions": qos.avoid_ros_namespace_conventions}


RECORDER = (
    Spec("output", "", "-", "bag file (.mcap); '' = rpr_<date>-<time>.mcap here"),
    Spec("topics", [t.relative for t in topics.ALL + topics.DESCRIPTION_TOPICS]
         + [topics.PARAMETER_EVENTS.name], "-",
         "topics to record, relative names in the node's namespace (default: every rpr/* "
         "topic and clock, i.e. /rpr/..., /clock without a namespace, the robot's description "
         "and TF for Foxglove's 3D panel, and /parameter_events)"),
    Spec("overwrite", False, "-", "replace an existing output file"),
    Spec("compression", "zstd", "-", "chunk compression", choices=tuple(COMPRESSION)),
    Spec("flush_period", 0.5, "s", "longest time data stays unwritten (loss on SIGKILL)",
         0.01, 10.0),
    Spec("chunk_size", 2 ** 20, "bytes", "messages per chunk at most", 1024, 2 ** 30),
    Spec("queue_depth", 1000, "-", "subscription queue depth (KEEP_LAST)", 1, 100_000),
    Spec("manipulator", "", "-", "1rpr | 2rpr | 3rpr | YAML path whose parameters are "
         "recorded as metadata ('' = none)"),
    next(s for s in parameters.SHARED if s.name == "overrides"),
    next(s for s in parameters.SIMULATOR if s.name == "modes"),
    # what a closed loop ran with, recorded (record rpr_flex_ros_control) when the recorded
    # manipulator is in effort mode (overrides actuation.mode=effort, or its file)
    dataclasses.replace(parameters.SYNC_SPEC,
                        choices=(*parameters.SYNC_SPEC.choices, IN_PROCESS),
                        description="how the recorded loop was closed: the simulator's sync "
                        f"(free, lockstep), or {IN_PROCESS} (its parameter controller)"),
    parameters.LAW_SPEC,
    parameters.GAINS_SPEC,
    Spec("gate_topic", topics.PLATFORM_POSE.relative, "-", "subscribed last, once every other "
         "topic has a matched publisher ('' = no gate)"),
    Spec("gate_timeout", 30.0, "s", "open the gate anyway after this long, naming the topics "
         "still without a publisher (the gate waits for a trajectory node's or a controller's "
         "topics only where the simulator listens to them)", 0.0, 3600.0),
)


class Recorder(Node):
    """recorder_node: the topic list into one MCAP bag, see the module docstring."""
    def __init__(self):
        super().__init__(NAME)
        p = parameters.declare(self, RECORDER)
        m = parameters.manipulator(p, modes=p["modes"]) if p["manipulator"] else None
        package = package_metadata(p["manipulator"], m.to_dict()) if m else package_metadata()
        control = None
        if m and m.effort_mode:  # every gain recorded: the given ones over the defaults
            given = dict(schema.parse_override(g) for g in p["gains"] or ())
            try:
                gains = gains_record(p["law"], given)
            except ControllerError as exc:  # the controller's own node says it in its line
                self.get_logger().warning(f"{exc}: the bag's control record holds the gains "
                                          "given only")
                gains = given
            control = control_metadata(p["sync"], p["law"], gains)
        self.wanted = self._topic_list(p["topics"])  # before a bag exists
        resolve = self.resolve_topic_name
        # the gate never waits for the views (a simulator without tf2_msgs has no /tf) ...
        self.optional = {resolve(t.relative) for t in topics.DESCRIPTION_TOPICS}
        # ... and for a peer's topics only while a node of the pipeline listens to them
        self.peers = {resolve(t.relative): resolve(shows.relative)
                      for t, shows in PEER_TOPICS.items()}
        # an in-process loop's simulator publishes the commands itself, from t = 0: awaited
        self.own_commands = resolve(topics.EFFORT_COMMAND.relative) if (
            control and p["sync"] == IN_PROCESS) else None
        self.launch = claim.LaunchCheck(self)  # a launch's recorder records its own pipeline
        output = p["output"] or time.strftime("rpr_%Y%m%d-%H%M%S.mcap")
        self.bag = BagWriter(output, overwrite=p["overwrite"], compression=p["compression"],
                             chunk_size=p["chunk_size"], flush_period=p["flush_period"])
        self.bag.add_metadata(PACKAGE_RECORD, package)
        if control:
            self.bag.add_metadata(CONTROL_RECORD, control)
        self.depth = p["queue_depth"]
        gate = self.resolve_topic_name(p["gate_topic"]) if p["gate_topic"] else ""
        self.gate = gate if gate in self.wanted else ""
        self.gate_deadline = time.monotonic() + p["gate_timeout"]
        self.subs = {}
        self.types = {}
        self.channels = {}
        self.warned = set()  # (topic, type) of publishers not recorded, each named once
        self.create_timer(GATE_POLL, self._connect)
        self.create_timer(p["flush_period"] / 2, self._flush)  # unwritten data < 1.5 periods
        self._connect()

    def _topic_list(self, names) -> list[str]:
        """The fully qualified names of the topics parameter, each once; ParameterError for
        an empty list or anything that is not a topic name."""
        example = "e.g. topics:=[/clock,/rpr/platform_pose]"
        if not isinstance(names, (list, tuple)) or not names or \
                not all(isinstance(n, str) for n in names):
            raise ParameterError(f"parameter topics = {list(names or [])!r}: must be a "
                                 f"non-empty list of topic names, {example}")
        try:
            return list(dict.fromkeys(self.resolve_topic_name(n) for n in names))
        except Exception as exc:  # rclpy's name validation raises its own types
            why = str(exc).split("\n")[0].split(", at /")[0]  # rcl appends its source line
            raise ParameterError(f"parameter topics = {list(names)!r}: {why}") from None

    def _bag_name(self, name: str) -> str:
        """A topic as the bag names it: without this node's namespace, as the contract
        (topics.py) and `rpr-flex analyze` know it."""
        ns = self.get_namespace()
        return name[len(ns):] if ns != "/" and name.startswith(ns + "/") else name

    def _connect(self) -> None:
        """Subscribe to each topic once it has a publisher (type and QoS from its offers, as
        rosbag2 does); the gate topic last, once every awaited topic has a matched
        publisher. A recorder started by a launch subscribes nothing before it knows the
        simulator on its graph is its launch's (claim.LaunchCheck)."""
        if not self.launch.ours():
            return
        for name in self.wanted:
            if name not in self.subs and name != self.gate:
                self._subscribe(name)
        if self.gate and self.gate not in self.subs:
            missing = [n for n in self.wanted if n != self.gate and self._awaited(n) and
                       (n not in self.subs or self.subs[n].get_publisher_count() == 0)]
            late = time.monotonic() > self.gate_deadline
            if (not missing or late) and self._subscribe(self.gate):
                if missing:
                    self.get_logger().warning(f"no publisher yet on {', '.join(missing)} after "
                                              "gate_timeout; recording anyway")
                self.get_logger().info(f"recording {len(self.subs)} topics to {self.bag.path}")

    def _awaited(self, name: str) -> bool:
        """Whether the gate waits for a publisher on topic `name`: the simulator's always, a
        peer's (trajectory node, controller) only where a node other than this one
        subscribes to the topic the peer's presence shows in (the simulator to
        /rpr/actuator_command with reference_source topic, to /rpr/effort_command in effort
        mode), so a run without that peer records at once; the commands of an in-process
        loop (sync in-process), which the simulator publishes, always."""
        if name in self.optional:
            return False
        if name not in self.peers or name == self.own_commands:
            return True
        listened = self.peers[name]
        me = (self.get_name(), self.get_namespace())
        return any((i.node_name, i.node_namespace) != me
                   for i in self.get_subscriptions_info_by_topic(listened))

    def _subscribe(self, name: str) -> bool:
        """Subscribe to name with the type its publishers offer: the contract's where one
        of them offers it, else the first one installed here; publishers of other types
        (a foreign peer, a type this install lacks) are not recorded, named once each."""
        offers = self.get_publishers_info_by_topic(name)
        contract = topics.BY_NAME.get(self._bag_name(name))
        offered = list(dict.fromkeys(o.topic_type for o in offers))
        if contract is not None and contract.type in offered:
            offered.remove(contract.type)
            offered.insert(0, contract.type)
        chosen = msg_class = None
        for type_name in offered:
            try:
                msg_class = message_class(type_name)
            except RprFlexError:
                continue
            chosen = type_name
            break
        self._name_foreign(name, offered, chosen)
        if chosen is None:
            return False
        offers = [o for o in offers if o.topic_type == chosen]
        self.types[name] = chosen
        every = [o.qos_profile for o in offers]
        qos = QoSProfile(
            depth=self.depth, history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE
            if all(q.reliability == ReliabilityPolicy.RELIABLE for q in every)
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL
            if all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in every)
            else DurabilityPolicy.VOLATILE)
        self.subs[name] = self.create_subscription(
            msg_class, name,
            lambda data, n=name: self._on_message(n, data), qos, raw=True)
        return True

    def _name_foreign(self, name: str, offered, chosen: str | None) -> None:
        """One warning for each type offered on name that is not recorded."""
        for type_name in offered:
            if type_name != chosen and (name, type_name) not in self.warned:
                self.warned.add((name, type_name))
                self.get_logger().warning(
                    f"not recording the publisher(s) of {type_name} on {name}: "
                    + (f"recording its {chosen} messages" if chosen else
                       "the type is not installed here, or not one the topic carries"))

    def _check_foreign(self) -> None:
        """A publisher of another type that came after the subscription: named once."""
        for name, sub in self.subs.items():
            if self.count_publishers(name) > sub.get_publisher_count():
                offered = {o.topic_type for o in self.get_publishers_info_by_topic(name)}
                self._name_foreign(name, sorted(offered), self.types[name])

    def _on_message(self, topic: str, data: bytes) -> None:
        """A write error (full disk...) propagates out of spin: main reports it, exits 2."""
        received = time.time_ns()
        ch = self.channels.get(topic)
        if ch is None:
            offers = [qos_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)
                      if i.topic_type == self.types[topic]]
            ch = self.channels[topic] = self.bag.add_topic(self._bag_name(topic),
                                                           self.types[topic], qos_yaml(offers))
        self.bag.write(ch, data, received)

    def _flush(self) -> None:
        self.bag.flush_if_due()
        self._check_foreign()

    def run(self, stop, spinner: process.Spinner) -> None:
        """Record until SIGINT / SIGTERM; a write error (full disk...) propagates: exit 2."""
        spinner.start()
        spinner.until(stop)

    def close(self) -> None:
        """Finish the bag (summary, indexes, rosbag2 record), also after an error."""
        try:
            if self.launch.passed:
                self.bag.finish()
            else:  # a launch's recorder that found no pipeline of its launch: no bag
                self.bag.abort()
        finally:
            counts = ", ".join(f"{t} {c.count}" for t, c in self.channels.items())
            print(f"[INFO] [{NAME}]: wrote {self.bag.path}: {self.bag.message_count} messages"
                  f" ({counts or 'none'})", file=sys.stderr)
            self.destroy_node()


def main(args=None, stop=None) -> int:
    """Run the node (console script: nodes.start.recorder, which makes stop first)."""
    return process.run(NAME, Recorder, args, stop)
