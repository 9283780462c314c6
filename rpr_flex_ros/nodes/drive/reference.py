"""The prescribed drive sources: the built-in reference, or the trajectory node's preview.

internal: the manipulator file's Eq 22 reference, computed in the kernel; no peer.
topic: the moving constraints (rho_d, theta_d, phi_p) from /rpr/actuator_command previews,
waited for while they do not reach the time needed, so the result never depends on message
timing; only previews of this manipulator's kinematics from one trajectory node are taken.
"""
from __future__ import annotations

from ... import topics
from .. import messages, process, qos
from ..preview import Preview, identity
from ..waiting import NOTICE, wait
from .source import Command, DriveSource, Halted


class Internal(DriveSource):
    """reference_source internal: the manipulator file's built-in Eq 22 drive."""
    def describe(self) -> str:
        """The source in the node's start-up line."""
        return "reference internal"

    def command(self, k: int, halted: Halted) -> Command:
        """The built-in drive: nothing to take (the simulation computes it)."""
        return Command()


class TopicPreview(DriveSource):
    """The preview of a trajectory node, which runs on /clock: /clock 0 goes out first (a
    node left at a later time by an earlier run sees the clock go back and sends the preview
    from t = 0 again)."""

    clock_first = True
    follows_preview = True

    def __init__(self, node) -> None:
        self.node, self.m = node, node.m
        self.rate, self.peer_timeout = node.rate, node.peer_timeout
        self.clock_pub = node.pub[topics.CLOCK]
        self.drive_names = topics.drive_names(self.m.driven_chain)
        self.kinematics = identity(self.m)[0]
        self.preview = Preview()
        self.first_preview = None  # what the first start held: a reset holds it again
        self.followed = None    # the source (trajectory node) of the first preview taken
        self.refused = set()    # identities refused (one error line each)
        self.sub = node.create_subscription(
            messages.message_type(topics.ACTUATOR_COMMAND), topics.ACTUATOR_COMMAND.relative,
            self._on_command, qos.subscriber(topics.ACTUATOR_COMMAND))

    def describe(self) -> str:
        """The source in the node's start-up line."""
        return "reference topic"

    def wait_for_peers(self, stop) -> bool:
        """Until the trajectory node listens to /clock; a latched preview from t = 0 without a
        /clock listener (a replayed bag) will do."""
        return process.wait_for_subscribers(self.node, self.clock_pub, 1, stop,
                                            enough=lambda: self.preview.covers(0))

    def restart(self, reset: bool) -> None:
        """A reset from t > 0 takes back the preview held at the first start: the trajectory
        node sends the next ones once it sees the clock go back, which it may see late."""
        if reset:
            self.preview.restore(self.first_preview)

    def initial(self, halted: Halted) -> Command | None:
        """The drive at t = 0 from the preview (kept for a reset); None if halted first."""
        command = self._drive(0, halted)
        if command is not None and self.first_preview is None:
            self.first_preview = self.preview.snapshot()
        return command

    def command(self, k: int, halted: Halted) -> Command | None:
        """The drive at t_k+1 from the preview (waited for); None if halted first."""
        return self._drive(k + 1, halted)

    def _drive(self, k: int, halted: Halted) -> Command | None:
        """The moving constraints at t_k, waited for; PeerError after peer_timeout of
        silence (before t = 0 a trajectory node that is not there yet is not silent)."""
        t_ns = messages.sample_ns(k, self.rate)
        name = self.sub.topic_name

        def have() -> str:
            span = self.preview.span_ns()
            return (f"have {span[0] / messages.NS:g}..{span[1] / messages.NS:g} s" if span
                    else "none yet")

        sample = wait(
            lambda timeout: self.preview.wait(t_ns, timeout), halted,
            self.node.get_logger().info,
            lambda _again: f"waiting for {name} to reach t = {t_ns / messages.NS:g} s "
                           f"({have()})",
            hint_at_once=k == 0, timeout=self.peer_timeout,
            expired=lambda: f"{name} silent for {self.peer_timeout:g} s (peer_timeout): "
                            f"nothing reached t = {t_ns / messages.NS:g} s ({have()}); the "
                            "trajectory node died or waits for subscribers of "
                            f"{topics.REFERENCE_POSE.name} (wait_for_subscribers)",
            absent=lambda: k == 0 and not self.sub.get_publisher_count())
        if sample is None:
            return None
        self.preview.discard_before(t_ns)
        return Command(drive=sample)

    def _on_command(self, msg) -> None:
        if list(msg.joint_names) != self.drive_names:
            self.node.get_logger().error(
                f"ignoring {topics.ACTUATOR_COMMAND.name} for joints {list(msg.joint_names)}, "
                f"expected {self.drive_names}", throttle_duration_sec=NOTICE)
            return
        if not self._accepted(msg.header.frame_id):
            return
        self.preview.add(*messages.command_samples(msg))

    def _accepted(self, frame_id: str) -> bool:
        """A preview of this pipeline: computed for this manipulator's kinematics, by the
        one trajectory node followed since the first preview; any other is refused, logged
        once."""
        kinematics, source = messages.pipeline_identity(frame_id)
        if kinematics == self.kinematics and self.followed in (None, source):
            self.followed = source
            return True
        if frame_id not in self.refused:
            self.refused.add(frame_id)
            why = (f"for another manipulator ({frame_id!r}; this one is {self.m.name}, "
                   f"kinematics {self.kinematics})" if kinematics != self.kinematics else
                   f"from a second trajectory publisher ({frame_id!r}; following source "
                   f"{self.followed})")
            self.node.get_logger().error(f"refusing {self.sub.topic_name} {why}: give each "
                                         "pipeline its own namespace (-r __ns:=/NAME)")
        return False

