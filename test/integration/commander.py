"""Test controller in its own process: answers every /rpr/joint_states sample with a fixed
/rpr/effort_command, good or deliberately bad, to show how the simulator takes bad commands.

Usage: commander.py KEY=VALUE ... [--ros-args ...]
  good=NAMES:EFFORTS   the command for samples k < from (default: none sent)
  bad=NAMES:EFFORTS    the command for samples k >= from (NAMES comma-separated, in any
                       order, repeats allowed; EFFORTS floats, nan and inf accepted)
  from=K               first sample answered with `bad` (default 0 with `bad`)
  shift=S              `bad` is stamped S samples after the state it answers (default 0)
  until=K              no answer from sample K on (default: answer to the end)
  twice=F              answer every sample a second time, same stamp, efforts times F
  rate=HZ              the simulator's publish_rate (default 1000)
Subscribes /rpr/tip_deflection too (the simulator's lockstep wait looks for a controller
reading both state topics). Answers only once the simulator's subscription has matched, as
controller_node does. Ends on SIGTERM / SIGINT.
"""
import sys
import threading
import time

from rclpy.node import Node

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import messages, process, qos


def command(text: str):
    names, efforts = text.split(":")
    return names.split(","), [float(e) for e in efforts.split(",")]


class Commander(Node):
    def __init__(self, options: dict[str, str]) -> None:
        super().__init__("commander")
        self.good = command(options["good"]) if "good" in options else None
        self.bad = command(options["bad"]) if "bad" in options else None
        self.first_bad = int(options.get("from", 0)) if self.bad else float("inf")
        self.shift = int(options.get("shift", 0))
        self.until = int(options["until"]) if "until" in options else None
        self.twice = float(options["twice"]) if "twice" in options else None
        self.rate = float(options.get("rate", 1000.0))
        self.pending: list[int] = []
        self.lock = threading.Lock()  # answered from callbacks and from the main loop
        self.pub = self.create_publisher(messages.message_type(topics.EFFORT_COMMAND),
                                         topics.EFFORT_COMMAND.name,
                                         qos.publisher(topics.EFFORT_COMMAND))
        for topic in (topics.TIP_DEFLECTION, topics.JOINT_STATES):
            self.create_subscription(
                messages.message_type(topic), topic.name,
                (lambda msg: self._on_state(msg)) if topic is topics.JOINT_STATES
                else (lambda msg: None), qos.subscriber(topic))

    def _on_state(self, msg) -> None:
        with self.lock:
            self.pending.append(messages.to_ns(msg.header.stamp))
        self._answer()

    def _answer(self) -> None:
        if self.pub.get_subscription_count() < 1:
            return
        with self.lock:
            self._send()

    def _send(self) -> None:
        while self.pending:
            k = messages.sample_index(self.pending.pop(0), self.rate)
            if self.until is not None and k >= self.until:
                continue
            use_bad = k >= self.first_bad
            chosen = self.bad if use_bad else self.good
            if chosen is None:
                continue
            stamp = messages.sample_ns(k + (self.shift if use_bad else 0), self.rate)
            for factor in (1.0,) if self.twice is None else (1.0, self.twice):
                msg = messages.new(topics.EFFORT_COMMAND, chosen[0])
                msg.header.stamp = messages.time_msg(stamp)
                msg.effort = [factor * e for e in chosen[1]]
                self.pub.publish(msg)

    def run(self, stop, spinner) -> None:
        spinner.start()
        print("commander: up", file=sys.stderr, flush=True)
        while not stop.requested:
            spinner.check()
            time.sleep(process.POLL)
            self._answer()

    def close(self) -> None:
        self.destroy_node()


if __name__ == "__main__":
    own = sys.argv[1:sys.argv.index("--ros-args")] if "--ros-args" in sys.argv else sys.argv[1:]
    options = dict(a.split("=", 1) for a in own)
    sys.exit(process.run("commander", lambda: Commander(options)))
