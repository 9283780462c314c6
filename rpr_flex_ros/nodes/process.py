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
NOTICE = 5.0  # s of waiting between two log lines about it
DISCOVERY_SETTLE = 0.5  # s from a node's creation to its t = 0: time to discover subscribers
MATCH_TIMEOUT = 2.0  # s for a discovered subscriber to match before t = 0
ACK_TIMEOUT = Duration(seconds=5.0)  # for the last samples to reach their subscribers


def wait_for_subscribers(node, pub, count: int, stop: Stop, hint: str = "",
                         enough=lambda: False) -> bool:
    """Block until pub has count matched subscriptions (counted on the writer's side, so a
    reliable sample published then reaches them) or enough() is true; False if a stop came
    first. The wait is logged at once and again every NOTICE seconds, with hint."""
    waited = 0
    while pub.get_subscription_count() < count and not enough() and not stop.requested:
        if waited % round(NOTICE / POLL) == 0:
            have = pub.get_subscription_count()
            node.get_logger().info(f"{'still ' if waited else ''}waiting for {count} "
                                   f"subscriber(s) of {pub.topic_name} (have {have}){hint}")
        time.sleep(POLL)
        waited += 1
    return not stop.requested


def settle_discovery(node, pubs, created: float, stop: Stop) -> None:
    """Before t = 0: give discovery DISCOVERY_SETTLE s from the node's creation (monotonic
    time `created`), then wait until every subscriber the graph knows of each publisher has
    matched it (at most MATCH_TIMEOUT s; one that never matches, e.g. with an incompatible
    QoS, is named). So a subscriber that existed before the run hears it from t = 0 without
    wait_for_subscribers; one that joins later misses what came before."""
    while not stop.requested and time.monotonic() - created < DISCOVERY_SETTLE:
        time.sleep(POLL)
    deadline = time.monotonic() + MATCH_TIMEOUT
    while not stop.requested:
        pending = [p.topic_name for p in pubs
                   if p.get_subscription_count() < node.count_subscribers(p.topic_name)]
        if not pending:
            return
        if time.monotonic() > deadline:
            node.get_logger().warning(f"a subscriber of {', '.join(pending)} did not match "
                                      f"within {MATCH_TIMEOUT:g} s (incompatible QoS?); "
                                      "starting without it")
            return
        time.sleep(POLL)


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
    node, code = None, 0
    try:
        node = make_node()
        node.run(stop)
    except RprFlexError as exc:
        code = _fail(name, node, exc)
    finally:
        if node is not None:
            code = _close(name, node, code)
        rclpy.try_shutdown()
    return code


def _close(name: str, node, code: int) -> int:
    """Deliver what was published, after a fault as after a clean stop (a fast failure right
    after the t = 0 sample must not take that sample with it), then close the node."""
    try:
        for pub in node.publishers:
            pub.wait_for_all_acked(ACK_TIMEOUT)
        node.close()
    except RprFlexError as exc:  # e.g. a bag that cannot be finished on a full disk
        return code or _fail(name, node, exc)  # one line: the first error only
    return code


def _fail(name: str, node, exc: RprFlexError) -> int:
    logger = node.get_logger() if node is not None else rclpy.logging.get_logger(name)
    logger.error(str(exc))
    return EXIT_ERROR
