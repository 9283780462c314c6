"""One node per name on a ROS graph: a node refuses to start where a node of its fully
qualified name already runs, naming that one and the namespace that would separate them.

Two pipelines started with the same names (`ros2 launch` twice on one ROS domain) would
otherwise both run, each simulator following both trajectory nodes and each recorder
writing both runs into its bag; ROS 2 itself only warns of a duplicate node name, and the
two share their parameter services. Each node publishes, latched on its private topic
topics.CLAIM, who it is and since when (wall clock), then reads that topic's claims for
CLAIM_SETTLE s (until every writer the graph lists has delivered, at most CLAIM_TIMEOUT s):
the older claim wins (ties by a random token), so of two nodes started at once exactly one
refuses. `refuse_duplicate(node)` is the one call, made at start-up before the node
publishes anything (nodes/parameters.declare makes it for every node).
"""
from __future__ import annotations

import json
import os
import socket
import time
import uuid

from std_msgs.msg import String

from .. import topics
from ..errors import PeerError
from . import qos
from .stop import POLL
from .taker import Taker

CLAIM_SETTLE = 0.5   # s for discovery to bring a running node's claim (~0.1 s on loopback)
CLAIM_TIMEOUT = 2.0  # s for every claim writer the graph knows of to deliver its claim


def _suggestion(namespace: str) -> str:
    base = namespace.strip("/")
    return f"{base}_2" if base else "run2"


def refuse_duplicate(node) -> None:
    """PeerError (one line) if a node of node's fully qualified name started before it
    still runs on this graph; else node keeps its claim (latched) while it lives."""
    mine = {"node": node.get_fully_qualified_name(), "pid": os.getpid(),
            "host": socket.gethostname(), "started_ns": time.time_ns(),
            "token": uuid.uuid4().hex}
    profile = qos.publisher(topics.CLAIM)
    node.claim_pub = node.create_publisher(String, topics.CLAIM.relative, profile)
    node.claim_pub.publish(String(data=json.dumps(mine)))
    taker = Taker(node, String, topics.CLAIM.relative, qos.subscriber(topics.CLAIM),
                  topics.CLAIM.max_bytes, lambda size: None)  # too large: not a claim
    claims, start = {}, time.monotonic()
    try:
        while True:
            for msg, _ in taker.take(POLL):
                try:
                    claim = json.loads(msg.data)
                    claims[claim["token"]] = claim
                except (ValueError, TypeError, KeyError):
                    continue  # not a claim of this package: nothing to compare
            waited = time.monotonic() - start
            if waited >= CLAIM_TIMEOUT or (waited >= CLAIM_SETTLE and len(claims) >= (
                    node.count_publishers(taker.topic_name))):
                break
    finally:
        taker.destroy()
    key = (mine["started_ns"], mine["token"])
    older = sorted((c for c in claims.values() if isinstance(c.get("started_ns"), int)
                    and (c["started_ns"], str(c["token"])) < key), key=lambda c: c["started_ns"])
    if older:
        first = older[0]
        since = time.strftime("%H:%M:%S", time.localtime(first["started_ns"] / 1e9))
        ns = _suggestion(node.get_namespace())
        raise PeerError(
            f"{mine['node']} already runs on this ROS graph (pid {first.get('pid')} on "
            f"{first.get('host')}, since {since}): a second pipeline with the same names "
            f"would mix both runs; start it in a namespace of its own, e.g. namespace:={ns} "
            f"(ros2 launch) or --ros-args -r __ns:=/{ns}")
