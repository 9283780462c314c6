"""A subscription whose messages the node's own loop takes, outside every executor.

The subscription sits in a callback group that no wait-set executor serves (`can_execute`
is always false), and the loop waits for its messages in a wait set of its own, as rclpy's
wait_for_message does. The simulator's lockstep loop so waits for each effort command
itself: no hand-over between threads, and no work for its MultiThreadedExecutor, whose
rclpy 7.1 busy loop (ros2/rclpy#1452) took a whole core per command stream. Only for nodes
spun by a wait-set executor (rclpy's SingleThreaded/MultiThreadedExecutor): the events
executor serves every subscription of a node whatever its group.
"""
from __future__ import annotations

import time

from rclpy.callback_groups import CallbackGroup
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy


class Unserved(CallbackGroup):
    """A callback group whose entities no executor ever runs."""

    def can_execute(self, entity) -> bool:
        """Never: no executor runs this group's entities."""
        return False

    def beginning_execution(self, entity) -> bool:
        """Never: no executor runs this group's entities."""
        return False

    def ending_execution(self, entity) -> None:
        """Nothing began, so nothing ends."""
        pass


class Taker:
    """Messages of one topic, taken by the caller: take(timeout) -> [(message, arrival)],
    arrival the time.monotonic() at which it was taken."""

    def __init__(self, node, msg_type, topic: str, qos) -> None:
        self.msg_type = msg_type
        self.most = qos.depth  # one take drains at most a full queue: a flood cannot hold it
        self.sub = node.create_subscription(msg_type, topic, _never_called, qos,
                                            callback_group=Unserved())
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)

    @property
    def topic_name(self) -> str:
        """The subscribed topic's resolved name."""
        return self.sub.topic_name

    def take(self, timeout: float) -> list:
        """The messages waiting (at most a queue's depth), after waiting up to timeout s
        (0: not at all) for one."""
        handle = self.sub.handle
        if timeout > 0:
            with handle:
                self._wait_set.clear_entities()
                self._wait_set.add_subscription(handle)
                self._wait_set.wait(round(timeout * 1e9))
        out = []
        with handle:
            while len(out) < self.most and \
                    (taken := handle.take_message(self.msg_type, False)) is not None:
                out.append((taken[0], time.monotonic()))
        return out


def _never_called(_msg) -> None:
    raise AssertionError("an Unserved subscription's callback ran")
