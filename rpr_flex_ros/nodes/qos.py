"""The rclpy QoS profiles of the topic contract: topics.Qos converted once, here."""
from __future__ import annotations

from functools import cache

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .. import topics


@cache
def profile(q: topics.Qos, subscriber: bool = False) -> QoSProfile:
    """The rclpy profile of a topic's QoS (the subscriber's depth where it has one)."""
    depth = q.subscriber_depth if subscriber and q.subscriber_depth else q.depth
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if q.reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if q.latched
                      else DurabilityPolicy.VOLATILE)


def publisher(topic: topics.Topic) -> QoSProfile:
    """The publisher profile of a topics.Topic."""
    return profile(topic.qos)


def subscriber(topic: topics.Topic) -> QoSProfile:
    """The subscriber profile of a topics.Topic."""
    return profile(topic.qos, subscriber=True)


STATE = profile(topics.STATE_QOS)  # for a topic outside the contract (test publishers)
