"""The in-process drive source: a controller plugin (control.plugin) in the simulator's own
loop, behind the guarded runner (control.runner), as the offline closed loop runs it.

At t_k the plugin reads the state of sample k (what the simulator publishes, of the kinds it
reads) and its efforts are held over [t_k, t_k+1] (zero-order hold): the stamps and numbers
of a lockstep loop with controller_node, without a DDS round trip per sample. Every command
still goes out on /rpr/effort_command, stamped t_k, so a bag records it as in lockstep. The
plan the plugin tracks follows the trajectory node's live changes (nodes.changes); its gains
are live parameters, checked before they are used. A failing update ends the run with one
line (exit 2); one that never returns is ended by the runner's watchdog, from its own
thread, after what was published has been delivered.
"""
from __future__ import annotations

import dataclasses
import threading

import numpy as np

from ... import schema, topics
from ...control import loading
from ...control.plugin import Sensors
from ...control.runner import Runner
from ...errors import ParameterError, PeerError
from .. import cdr, messages, process, qos
from ..changes import Changes
from .effort import publisher_nodes
from .source import Command, DriveSource, Halted


class InProcess(DriveSource):
    """A controller plugin run in the simulator's own loop: each sample's state handed to
    the plugin and its efforts applied with no DDS round trip; the applied commands
    published on /rpr/effort_command for the record."""

    def __init__(self, node, name: str, gains: dict, update_timeout: float) -> None:
        self.node, self.m, self.rate, self.name = node, node.m, node.rate, name
        log = node.get_logger()
        self.changes = Changes(self.m, log)
        self.plugin = loading.configured(self.m, name, gains, rate=self.rate,
                                         plan=self.changes.plan, log=log)
        self.runner = Runner(self.plugin, name, timeout=update_timeout, log=log,
                             expire=lambda message: process.abandon(node, message))
        self.sensors = Sensors(self.m, self.plugin.reads)
        self.pub = node.create_publisher(messages.message_type(topics.EFFORT_COMMAND),
                                         topics.EFFORT_COMMAND.relative,
                                         qos.publisher(topics.EFFORT_COMMAND))
        # the applied command as CDR bytes laid out once (its frame: the pipeline's base)
        self.msg = cdr.JointState(self.m.actuated, cdr.EFFORTS, node.outputs.frames.base)
        self.me = f"{node.get_namespace().rstrip('/')}/{node.get_name()}"
        self.y = None          # the state [X, X'] of the sample last published
        self.answered = -1.0   # s: the sample last answered (-1: none yet)
        # handed from the executor's thread to the loop's, applied before the next update
        self.pending_plan = self.pending_gains = None
        self.handoff = threading.Lock()
        self.gains = self.plugin.gains  # the latest accepted, pending or applied
        node.create_subscription(messages.message_type(topics.TRAJECTORY_CHANGES),
                                 topics.TRAJECTORY_CHANGES.relative, self._on_changes,
                                 qos.subscriber(topics.TRAJECTORY_CHANGES))

    def describe(self) -> str:
        """The source in the node's start-up line."""
        return f"efforts on {', '.join(self.m.actuated)} from controller {self.name} (in process)"

    def check_peers(self) -> None:
        """PeerError when another node publishes /rpr/effort_command: its commands would not
        be applied, yet a bag would record them beside this loop's."""
        others = [n for n in publisher_nodes(self.node, self.pub.topic_name) if n != self.me]
        if others:
            raise PeerError(f"{', '.join(others)} publish(es) {self.pub.topic_name}, which "
                            f"controller {self.name} drives in this node's loop: run it "
                            "without the simulator's controller (controller:='', "
                            "sync:=lockstep) or the other node in a namespace of its own")

    def restart(self, reset: bool) -> None:
        """A reset restarts the plugin's run state (a first start needs none)."""
        if reset:  # the run restarts at t = 0 from its initial state
            self.runner.reset()
            self.answered = -1.0

    def observe(self, t_ns: int, res) -> None:
        """The state of the sample about to go out: what the plugin reads next."""
        self.y = np.concatenate((res.x[0], res.xd[0]))

    def command(self, k: int, halted: Halted) -> Command:
        """The plugin's efforts for the state of sample k, published stamped t_k."""
        self._apply_pending()
        t = k / self.rate  # the offline loop's and controller_node's t_k, to the bit
        u = self.runner(t, self.sensors(self.y))
        self.answered = t
        self.pub.publish(self.msg.encode(messages.sample_ns(k, self.rate), u))
        return Command(effort=u)

    def _apply_pending(self) -> None:
        if self.pending_plan is None and self.pending_gains is None:
            return  # the common case: nothing handed over, no lock taken
        with self.handoff:
            plan, gains = self.pending_plan, self.pending_gains
            self.pending_plan = self.pending_gains = None
        if plan is not None:
            self.runner.follow(plan)
            self.changes.adopt(plan, self.answered)
        if gains is not None:
            self.runner.retune(gains)

    def _on_changes(self, msg) -> None:
        """The executor's thread: check a change list (bounded), hand its plan to the loop."""
        plan = self.changes.check(msg)
        if plan is not None:
            with self.handoff:
                self.pending_plan = plan

    def retune(self, changed: dict) -> str | None:
        """Live gains.NAME values (the executor's thread): None when accepted (used from the
        next sample), else the reason they are refused (not finite, out of range)."""
        with self.handoff:
            values = {**dataclasses.asdict(self.gains),
                      **{name.removeprefix("gains."): value for name, value in changed.items()}}
            try:
                self.gains = self.pending_gains = schema.build(type(self.gains), values,
                                                               "gains")
            except ParameterError as exc:
                return str(exc)
        return None

    def diagnostics(self) -> dict[str, str]:
        """The plugin's update latency (wall clock) and its deadline misses (updates longer
        than the sample period)."""
        f = self.runner.figures()
        return {"controller": f"{self.name} (in process)",
                "controller_latency_median_ms": f"{f['latency_median_ms']:.4f}",
                "controller_latency_p99_ms": f"{f['latency_p99_ms']:.4f}",
                "controller_latency_worst_ms": f"{f['latency_worst_ms']:.4f}",
                "controller_deadline_misses": str(f["deadline_misses"]),
                "controller_updates": str(f["updates"])}
