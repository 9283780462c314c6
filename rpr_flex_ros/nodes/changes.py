"""The reference plan a controller follows: the trajectory node's accepted live changes.

The trajectory node publishes every change it accepted (latched JSON on
/rpr/trajectory_changes, with the starting circle's digest); a controller, in its own node
or in the simulator's loop, follows that plan so that it blends as the recorded reference
does. A list is decoded within bounds (messages.read_trajectory_changes), must change this
controller's circle, and is checked in bounded time (Plan.check_reachable) before it is
followed; a bad one is ignored with one error line. No rclpy here: the node subscribes and
passes each message to `check` (any thread), then `adopt`s the plan where its plugin runs.
"""
from __future__ import annotations

from .. import topics
from ..errors import ParameterError, WorkspaceError
from ..model.trajectory import Plan
from . import messages, parameters
from .preview import identity
from .waiting import NOTICE

MAX_CHANGE_LINES = 3  # new trajectory changes logged one by one; more: in one line


class Changes:
    """Live trajectory changes as the followed plan: a change list checked (bounded, one
    line for a bad one) and adopted at the sample it takes effect."""

    def __init__(self, m, log) -> None:
        self.m, self.log = m, log
        self.plan = Plan(m)  # the plan followed (adopt)
        self.text: str | None = None  # the last list accepted by check, as received

    def check(self, msg) -> Plan | None:
        """The plan of a change list, checked; None for the list accepted last (a repeat
        costs no work) and for a bad one (one error line)."""
        if msg.data == self.text:
            return None
        try:
            trajectory, rows = messages.read_trajectory_changes(msg)
            if trajectory != identity(self.m)[1]:
                raise ValueError(f"they change a circle (trajectory={trajectory}) that is not "
                                 f"this node's (trajectory={identity(self.m)[1]}): start both "
                                 "nodes with the same manipulator, overrides and circle")
            plan, blend = Plan(self.m), parameters.BLEND_TIME
            for start, blend_time, fields in rows:
                if not start >= 0.0:
                    raise ValueError(f"start_s = {start:g} s is before t = 0")
                if not blend.lo <= blend_time <= blend.hi:
                    raise ValueError(f"blend_time_s = {blend_time:g} s is not {blend.limits()}")
                plan = plan.changed(start, blend_time, **fields)
            plan.check_reachable()
        except (ValueError, ParameterError, WorkspaceError) as exc:
            self.log.error(f"ignoring {topics.TRAJECTORY_CHANGES.name}: {exc}",
                           throttle_duration_sec=NOTICE)
            return None
        self.text = msg.data
        return plan

    def adopt(self, plan: Plan, answered: float) -> None:
        """plan (from check) is followed from now on, the samples up to t = answered s
        (-1: none) having been answered along the former one: say which changes are new,
        and one error line for those that came too late for samples already answered."""
        old = self.plan.changes
        new = plan.changes[len(old):] if plan.changes[:len(old)] == old else plan.changes
        self.plan = plan
        late = [c.start for c in new if c.start <= answered]
        if late:
            self.log.error(f"trajectory change from t = {min(late):g} s came after this node "
                           f"had answered t = {answered:g} s: those samples tracked the former "
                           "reference")
        if len(new) > MAX_CHANGE_LINES:  # one line for a long list, not one per change
            self.log.info(f"following {len(new)} trajectory changes from t = "
                          f"{new[0].start:g} s to t = {new[-1].start:g} s")
        else:
            for c in new:
                self.log.info(f"following the trajectory change from t = {c.start:g} s over "
                              f"{c.blend_time:g} s")
