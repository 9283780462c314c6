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

A recorder is no pipeline node, so one launch's recorder is no duplicate of a pipeline that
runs without one: a launch names itself in each claim (LAUNCH_ENV) and its recorder records
nothing before the pipeline's claims show they are its launch's (LaunchCheck).
"""
from __future__ import annotations

import json
import math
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
# The launch a node was started by: pipeline.launch.py gives its nodes one id in this
# environment variable, and each claim carries it, so a launched recorder records its own
# pipeline only (LaunchCheck); '' = started on its own.
LAUNCH_ENV = "RPR_FLEX_LAUNCH"
# The pipeline's nodes whose claims a launched recorder reads: the simulator must be its
# launch's; a trajectory node or controller there must be too (where one runs).
SIMULATOR, TRAJECTORY, CONTROLLER = "simulator_node", "trajectory_node", "controller_node"
PIPELINE = (SIMULATOR, TRAJECTORY, CONTROLLER)


def _suggestion(namespace: str) -> str:
    base = namespace.strip("/")
    return f"{base}_2" if base else "run2"


def refuse_duplicate(node) -> None:
    """PeerError (one line) if a node of node's fully qualified name started before it
    still runs on this graph; else node keeps its claim (latched) while it lives."""
    mine = {"node": node.get_fully_qualified_name(), "pid": os.getpid(),
            "host": socket.gethostname(), "started_ns": time.time_ns(),
            "token": uuid.uuid4().hex, "launch": os.environ.get(LAUNCH_ENV, "")}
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
    older = sorted((c for c in claims.values() if _key(c) < _key(mine)), key=_key)
    if older:
        raise PeerError(_refusal(mine["node"], older[0], node.get_namespace(), "a second "
                                 "pipeline with the same names would mix both runs"))


def _key(claim: dict) -> tuple:
    """Which of two claims is older (the one that wins); a malformed one never wins."""
    started = claim.get("started_ns")
    return (started, str(claim.get("token"))) if isinstance(started, int) else (math.inf, "")


def _refusal(name: str, first: dict, namespace: str, why: str) -> str:
    since = time.strftime("%H:%M:%S", time.localtime(first["started_ns"] / 1e9))
    ns = _suggestion(namespace)
    return (f"{name} already runs on this ROS graph (pid {first.get('pid')} on "
            f"{first.get('host')}, since {since}): {why}; start it in a namespace of its "
            f"own, e.g. namespace:={ns} (ros2 launch) or --ros-args -r __ns:=/{ns}")


class LaunchCheck:
    """Whether the pipeline on a launched node's graph is its launch's (a node started on
    its own, without LAUNCH_ENV, passes at once). `ours()` is true once the simulator's
    claim of this launch has been read CLAIM_SETTLE s ago and no pipeline node of another
    launch (PIPELINE) claimed its name before this launch's node of that name did; false
    while another launch's is there and this launch's has not claimed yet (it will, and
    refuse to start); PeerError (one line) where this launch's node lost to it: what runs
    is another pipeline, whose run a recorder would write."""

    def __init__(self, node) -> None:
        self.launch = os.environ.get(LAUNCH_ENV, "")
        self.node, self.claims, self.seen = node, {name: {} for name in PIPELINE}, None
        self.passed = not self.launch  # ours() was true once
        private = topics.CLAIM.name.removeprefix("~/")  # the claim topic of a node NAME
        for name in PIPELINE if self.launch else ():
            node.create_subscription(String, f"{name}/{private}",
                                     lambda msg, n=name: self._on_claim(n, msg),
                                     qos.subscriber(topics.CLAIM))

    def _on_claim(self, name: str, msg) -> None:
        try:
            claim = json.loads(msg.data)
            if isinstance(claim["started_ns"], int):
                self.claims[name][str(claim["token"])] = claim
        except (ValueError, TypeError, KeyError):
            return  # not a claim of this package

    def ours(self) -> bool:
        """Whether the pipeline on the graph is this launch's (see the class)."""
        if self.passed:
            return True
        for claims in self.claims.values():
            mine = min((c for c in claims.values() if c.get("launch") == self.launch),
                       key=_key, default=None)
            other = min((c for c in claims.values() if c.get("launch") != self.launch),
                        key=_key, default=None)
            if other is not None and (mine is None or _key(other) < _key(mine)):
                if mine is None:
                    return False
                raise PeerError(_refusal(other["node"], other, self.node.get_namespace(),
                                         f"{self.node.get_name()} would record that "
                                         "pipeline's run, not its launch's"))
        if not any(c.get("launch") == self.launch for c in self.claims[SIMULATOR].values()):
            return False
        self.seen = self.seen or time.monotonic()
        self.passed = self.passed or time.monotonic() - self.seen >= CLAIM_SETTLE
        return self.passed
