"""Replay: republish a bag's CDR messages on their topics, log-time gaps divided by `rate`;
the bag's own /clock messages drive subscribers that use sim time. Each topic of the contract
goes out with its contract QoS (topics.py: the latched /rpr/actuator_command transient
local, so a replayed bag drives a simulator), under its relative name (a namespace given
with --ros-args -r __ns:=/NAME applies); other topics reliable, volatile."""
from __future__ import annotations

import time

import rclpy
from rclpy.duration import Duration

from .. import topics as contract
from ..bag.reader import Bag
from ..errors import RprFlexError
from . import qos
from .messages import message_class

WAIT_TIMEOUT = 30.0  # s for subscribers to appear
ACK_TIMEOUT = Duration(seconds=5.0)  # for a latched message to reach its subscribers


def _sleep_until(target: float, context) -> None:
    while context.ok():
        left = target - time.monotonic()
        if left <= 0:
            return
        time.sleep(min(left, 0.1))


def replay(path, rate: float = 1.0, topics=None, loop: bool = False,
           wait_for_subscribers: int = 0, args=None, packages=()) -> int:
    """Publish and return the number of messages sent (stops early on Ctrl-C). Only types
    of the topic contract's message packages, or of `packages`, are imported (bag.reader)."""
    if not rate > 0:
        raise RprFlexError(f"--rate = {rate} must be > 0")
    with Bag(path, packages) as bag:
        types = bag.topics
        chosen = [t for t in (topics or types) if t in types]
        unknown = sorted(set(topics or []) - set(types))
        if unknown:
            raise RprFlexError(f"{path} has no topic {', '.join(unknown)} "
                               f"(it has {', '.join(types)})")
        messages = list(bag.raw(chosen))
    context = rclpy.Context()
    rclpy.init(args=args, context=context)
    node = rclpy.create_node("replay", context=context)
    sent = 0
    try:
        pubs = {t: node.create_publisher(message_class(types[t]), t.lstrip("/"),
                                         qos.publisher(contract.BY_NAME[t])
                                         if t in contract.BY_NAME else qos.STATE)
                for t in chosen}
        latched = {t for t in chosen if t in contract.BY_NAME and contract.BY_NAME[t].qos.latched}
        deadline = time.monotonic() + WAIT_TIMEOUT
        while context.ok() and any(p.get_subscription_count() < wait_for_subscribers
                                   for p in pubs.values()):
            if time.monotonic() > deadline:
                raise RprFlexError(f"fewer than {wait_for_subscribers} subscribers on some of "
                                   f"{', '.join(chosen)} after {WAIT_TIMEOUT:.0f} s")
            time.sleep(0.02)
        while context.ok() and messages:
            start, first = time.monotonic(), messages[0].log_time
            for m in messages:
                _sleep_until(start + (m.log_time - first) * 1e-9 / rate, context)
                if not context.ok():
                    break
                pubs[m.topic].publish(m.data)
                if m.topic in latched:  # history of 1: the next would replace it unseen
                    pubs[m.topic].wait_for_all_acked(ACK_TIMEOUT)
                sent += 1
            if not loop:
                break
        time.sleep(0.5)  # reliable delivery of the last messages
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return sent
