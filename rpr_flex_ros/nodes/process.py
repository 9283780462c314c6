"""Process life cycle shared by the nodes: init, run, clean stop on Ctrl-C / SIGTERM, exit code.

rclpy's own signal handlers are replaced by a flag (`Stop`) that the node's loop polls, so a
signal never interrupts a publish half-way: the node finishes the sample it is on, waits
for its reliable messages to be acknowledged, and exits 0 without a traceback. An error of
this package (bad parameter, unreachable trajectory, failed integration) is logged as one
line and exits 2, as the `rpr-flex` command does.
"""
from __future__ import annotations

import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from ..errors import RprFlexError
from .stop import Stop

EXIT_ERROR = 2
POLL = 0.01  # s between two looks at a publisher's subscription count
ACK_TIMEOUT = Duration(seconds=5.0)  # for the last samples to reach their subscribers


def wait_for_subscribers(node, pub, count: int, stop: Stop) -> bool:
    """Block until pub has count matched subscriptions (counted on the writer's side, so a
    reliable sample published then reaches them); False if a stop came first."""
    if pub.get_subscription_count() < count:
        node.get_logger().info(f"waiting for {count} subscriber(s) of {pub.topic_name}")
    while pub.get_subscription_count() < count and not stop.requested:
        time.sleep(POLL)
    return not stop.requested


def executor(node):
    """rclpy's events executor (C++ dispatch, in Jazzy since rclpy 7.1.4) with node added,
    for a node loop of spin_once(timeout): profiled, SingleThreadedExecutor spent more than
    half of the trajectory node's time collecting ready callbacks, one /clock at a time."""
    ex = EventsExecutor()
    ex.add_node(node)
    return ex


def run(name: str, make_node, args=None, stop: Stop | None = None) -> int:
    """Build the node with make_node(), call its run(stop), shut down; returns the exit code.
    stop: the flag made before the imports (nodes.start); a stop already requested exits 0."""
    stop = stop or Stop()
    if stop.requested:
        return 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl rejects malformed --ros-args before any node exists
        print(f"[ERROR] [{name}]: {exc}", file=sys.stderr)
        return EXIT_ERROR
    node = None
    try:
        node = make_node()
        node.run(stop)
        return 0
    except RprFlexError as exc:
        logger = node.get_logger() if node is not None else rclpy.logging.get_logger(name)
        logger.error(str(exc))
        return EXIT_ERROR
    finally:
        if node is not None:
            # deliver what was published, after a fault as after a clean stop: a fast failure
            # right after the t = 0 sample must not take that sample with it
            for pub in node.publishers:
                pub.wait_for_all_acked(ACK_TIMEOUT)
            node.close()
        rclpy.try_shutdown()
