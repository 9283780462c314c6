"""Process life cycle and the one spin model shared by the nodes.

Life cycle: init, run, clean stop on Ctrl-C / SIGTERM, exit code. rclpy's own signal
handlers are replaced by a flag (`Stop`) that the node's loop polls, so a signal never
interrupts a publish half-way: the node finishes the sample it is on, waits for its reliable
messages to be acknowledged, and exits 0 without a traceback. An error of this package (bad
parameter, unreachable trajectory, failed integration) is logged as one line and exits 2,
as the `rpr-flex` command does.

Spin model (every node): the node's callbacks (subscriptions, timers, services, actions) are
served by an executor in a thread of its own (`Spinner`), started by the node's run() when it
is ready for them; the main thread runs the node's loop (the simulator integrates, the others
wait for the stop flag). An exception in a callback stops the node as if raised in run().
"""
from __future__ import annotations

import os
import sys
import threading
import time

import rclpy
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from ..errors import RprFlexError
from .stop import POLL, Stop
from .waiting import polled, wait

EXIT_ERROR = 2
DISCOVERY_SETTLE = 0.5  # s from a node's creation to its t = 0: time to discover subscribers
MATCH_TIMEOUT = 2.0  # s for a discovered subscriber to match before t = 0
ACK_TIMEOUT = Duration(seconds=5.0)  # for the last samples to reach their subscribers
CALLBACK_GRACE = 2.0  # s a running callback has to end when the node closes


def wait_for_subscribers(node, pub, count: int, stop: Stop, hint: str = "",
                         enough=lambda: False) -> bool:
    """Block until pub has count matched subscriptions (counted on the writer's side, so a
    reliable sample published then reaches them) or enough() is true; False if a stop came
    first. The wait is logged at once and again every NOTICE seconds, with hint."""
    wait(polled(lambda: pub.get_subscription_count() >= count or enough()),
         lambda: stop.requested, node.get_logger().info,
         lambda again: f"{'still ' if again else ''}waiting for {count} subscriber(s) of "
                       f"{pub.topic_name} (have {pub.get_subscription_count()}){hint}")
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


class Spinner:
    """The node's callbacks served in a thread, by rclpy's events executor (C++ dispatch:
    profiled, SingleThreadedExecutor spent more than half of the trajectory node's time
    collecting ready callbacks, one /clock at a time). No callback of the package blocks:
    what a node's loop waits for it takes itself (nodes.taker)."""

    def __init__(self, node) -> None:
        self.executor = EventsExecutor()
        self.executor.add_node(node)
        self.error: BaseException | None = None
        self._closing = False
        self._thread = threading.Thread(target=self._spin, name="spinner", daemon=True)

    def start(self) -> None:
        """Start spinning in the thread."""
        self._thread.start()

    def _spin(self) -> None:
        try:
            while not self._closing:
                self.executor.spin_once(timeout_sec=POLL)
        except BaseException as exc:  # re-raised in the main thread by check()
            self.error = exc

    def check(self) -> None:
        """Raise, in the caller's thread, what a callback raised."""
        if self.error is not None:
            raise self.error

    def until(self, stop: Stop) -> None:
        """The main loop of a node whose work is all in callbacks: wait for the stop flag."""
        while not stop.requested:
            self.check()
            time.sleep(POLL)
        self.check()

    def close(self) -> bool:
        """Stop serving callbacks; False (and nothing shut down) when one is still running
        after CALLBACK_GRACE s: shutting the executor down under it aborts the process
        (rclpy's C++ events executor: exit 134, "terminate called without an active
        exception"), so the caller ends the process instead."""
        self._closing = True
        if self._thread.is_alive():
            self._thread.join(timeout=CALLBACK_GRACE)
            if self._thread.is_alive():
                return False
        self.executor.shutdown(timeout_sec=1.0)
        return True


def abandon(node, message: str) -> None:
    """End the process now, from any thread, with one error line and exit 2: for a loop
    stuck where nothing can interrupt it (a controller update that never returns). What
    was published is delivered first (a recorder keeps every sample before), and a node with
    a fault(message) method is told."""
    node.get_logger().error(message)
    if hasattr(node, "fault"):
        node.fault(message)
    for pub in node.publishers:
        pub.wait_for_all_acked(ACK_TIMEOUT)
    sys.stderr.flush()
    os._exit(EXIT_ERROR)


def run(name: str, make_node, args=None, stop: Stop | None = None) -> int:
    """Build the node with make_node(), call its run(stop, spinner), shut down; returns the
    exit code. stop: the flag made before the imports (nodes.start); a stop already requested
    exits 0. A node with a fault(message) method is told of an error before it closes."""
    stop = stop or Stop()
    if stop.requested:
        return 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl rejects malformed --ros-args before any node exists
        print(f"[ERROR] [{name}]: {exc}", file=sys.stderr)
        return EXIT_ERROR
    node = spinner = None
    code = 0
    try:
        node = make_node()
        spinner = Spinner(node)
        node.run(stop, spinner)
    except RprFlexError as exc:
        code = _fail(name, node, exc)
    finally:
        if node is not None:
            code = _close(name, node, spinner, code)
        rclpy.try_shutdown()
    return code


def _close(name: str, node, spinner, code: int) -> int:
    """Deliver what was published, after a fault as after a clean stop (a fast failure right
    after the t = 0 sample must not take that sample with it), then close the node."""
    try:
        for pub in node.publishers:
            pub.wait_for_all_acked(ACK_TIMEOUT)
        if spinner is not None and not spinner.close():
            node.get_logger().warning(f"a callback still runs after {CALLBACK_GRACE:g} s "
                                      "(a long controller update?): exiting without it")
            sys.stderr.flush()
            os._exit(code)
        node.close()
    except RprFlexError as exc:  # e.g. a bag that cannot be finished on a full disk
        return code or _fail(name, node, exc)  # one line: the first error only
    return code


def _fail(name: str, node, exc: RprFlexError) -> int:
    logger = node.get_logger() if node is not None else rclpy.logging.get_logger(name)
    logger.error(str(exc))
    if hasattr(node, "fault"):
        node.fault(str(exc))
    return EXIT_ERROR
