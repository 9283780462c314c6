"""recorder_node: raw (CDR) subscriptions to a topic list, written to one MCAP bag per run.

Each topic is subscribed once it has a publisher, with the type and a QoS adapted to the
publishers' offers (as rosbag2 does), and registered in the bag with those offers. The gate topic (/rpr/platform_pose) is subscribed last, once every other recorded topic has
a matched publisher: a simulator started with wait_for_subscribers >= 1 then begins only when
nothing can be missed. SIGINT/SIGTERM finish the bag; a SIGKILL loses at most flush_period.
"""
from __future__ import annotations

import importlib
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .. import topics
from ..bag.writer import COMPRESSION, PACKAGE_RECORD, BagWriter, package_metadata, qos_yaml
from ..errors import RprFlexError

GATE_POLL = 0.05  # s


def message_class(type_name: str):
    """'sensor_msgs/msg/JointState' -> the generated Python class."""
    pkg, kind, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        raise RprFlexError(f"message type {type_name} is not installed") from None


def qos_dict(qos) -> dict:
    """Plain dict of an rclpy QoSProfile, as bag.writer.qos_yaml takes it."""
    return {"history": qos.history.name.lower(), "depth": qos.depth,
            "reliability": qos.reliability.name.lower(),
            "durability": qos.durability.name.lower(),
            "deadline_ns": qos.deadline.nanoseconds, "lifespan_ns": qos.lifespan.nanoseconds,
            "liveliness": qos.liveliness.name.lower(),
            "liveliness_lease_duration_ns": qos.liveliness_lease_duration.nanoseconds,
            "avoid_ros_namespace_conventions": qos.avoid_ros_namespace_conventions}


def _param(kind, default, text, lo=None, hi=None):
    d = ParameterDescriptor(description=text, type=kind.value)
    if lo is not None and kind is Parameter.Type.DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
    elif lo is not None:
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    return default, d


T = Parameter.Type
PARAMETERS = {
    "output": _param(T.STRING, "", "bag file (.mcap); '' = rpr_<date>-<time>.mcap here"),
    "topics": _param(T.STRING_ARRAY, [t.name for t in topics.ALL],
                     "topics to record (default: every /rpr/* topic and /clock)"),
    "overwrite": _param(T.BOOL, False, "replace an existing output file"),
    "compression": _param(T.STRING, "zstd", "chunk compression: " + " | ".join(COMPRESSION)),
    "flush_period": _param(T.DOUBLE, 0.5, "s: longest time data stays unwritten (SIGKILL loss)",
                           0.01, 10.0),
    "chunk_size": _param(T.INTEGER, 2 ** 20, "bytes of messages per chunk at most", 1024, 2 ** 30),
    "queue_depth": _param(T.INTEGER, 1000, "subscription queue depth (KEEP_LAST)",
                          1, 100000),
    "manipulator": _param(T.STRING, "", "1rpr | 2rpr | 3rpr | YAML path recorded as metadata "
                          "('' = none)"),
    "modes": _param(T.INTEGER, 0, "assumed modes r of the recorded manipulator (0 = its YAML's)",
                    0, 6),
    "gate_topic": _param(T.STRING, topics.PLATFORM_POSE.name,
                         "subscribed last, once every other topic has a matched publisher "
                         "('' = no gate)"),
    "gate_timeout": _param(T.DOUBLE, 30.0, "s: open the gate anyway after this long", 0.0, 3600.0),
}


class Recorder(Node):
    def __init__(self):
        super().__init__("recorder")
        p = {name: self.declare_parameter(name, default, desc).value
             for name, (default, desc) in PARAMETERS.items()}
        package = self._package(p["manipulator"], p["modes"])  # bad name: fail before the file
        output = p["output"] or time.strftime("rpr_%Y%m%d-%H%M%S.mcap")
        self.bag = BagWriter(output, overwrite=p["overwrite"], compression=p["compression"],
                             chunk_size=p["chunk_size"], flush_period=p["flush_period"])
        self.bag.add_metadata(PACKAGE_RECORD, package)
        self.depth = p["queue_depth"]
        self.wanted = list(dict.fromkeys(p["topics"]))
        self.gate = p["gate_topic"] if p["gate_topic"] in self.wanted else ""
        self.gate_deadline = time.monotonic() + p["gate_timeout"]
        self.subs = {}
        self.types = {}
        self.channels = {}
        self.create_timer(GATE_POLL, self._connect)
        self.create_timer(p["flush_period"] / 2, self._flush)  # unwritten data < 1.5 periods
        self._connect()

    def _package(self, manipulator: str, modes: int) -> dict:
        if not manipulator:
            return package_metadata()
        from ..model import params
        m = params.load(manipulator, modes=modes or None)
        return package_metadata(manipulator, m.to_dict())

    def _connect(self) -> None:
        """Subscribe to each topic once it has a publisher (type and QoS from its offers, as
        rosbag2 does); the gate topic last, once every other topic has a matched publisher."""
        for name in self.wanted:
            if name not in self.subs and name != self.gate:
                self._subscribe(name)
        if self.gate and self.gate not in self.subs:
            missing = [n for n in self.wanted if n != self.gate and
                       (n not in self.subs or self.subs[n].get_publisher_count() == 0)]
            late = time.monotonic() > self.gate_deadline
            if (not missing or late) and self._subscribe(self.gate):
                if missing:
                    self.get_logger().warning(f"no publisher yet on {', '.join(missing)}; "
                                              f"recording anyway")
                self.get_logger().info(f"recording {len(self.subs)} topics to {self.bag.path}")

    def _subscribe(self, name: str) -> bool:
        offers = self.get_publishers_info_by_topic(name)
        if not offers:
            return False
        self.types[name] = offers[0].topic_type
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
            message_class(self.types[name]), name,
            lambda data, n=name: self._on_message(n, data), qos, raw=True)
        return True

    def _on_message(self, topic: str, data: bytes) -> None:
        """A write error (full disk...) propagates out of spin: main reports it, exits 2."""
        received = time.time_ns()
        ch = self.channels.get(topic)
        if ch is None:
            offers = [qos_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
            ch = self.channels[topic] = self.bag.add_topic(topic, self.types[topic],
                                                           qos_yaml(offers))
        self.bag.write(ch, data, received)

    def _flush(self) -> None:
        self.bag.flush_if_due()

    def close(self) -> None:
        self.bag.finish()
        counts = ", ".join(f"{t} {c.count}" for t, c in self.channels.items()) or "no messages"
        # printed, not logged: after SIGINT the context (and /rosout) is already shut down
        print(f"recorder_node: wrote {self.bag.path}: {self.bag.message_count} messages "
              f"({counts})", file=sys.stderr)


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = Recorder()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RprFlexError as exc:
        print(f"recorder_node: error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            try:
                node.close()
            except RprFlexError as exc:
                print(f"recorder_node: error: {exc}", file=sys.stderr)
                code = 2
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
