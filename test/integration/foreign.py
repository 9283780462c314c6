"""A foreign peer on the control topics, in its own process: what a controller must survive.

Usage: foreign.py changes FILE [--ros-args ...]
         publish FILE's text once on /rpr/trajectory_changes (latched, as the trajectory
         node does) and stay until SIGINT / SIGTERM
       foreign.py joints NAMES POSITIONS COUNT [--ros-args ...]
         once a node reads /rpr/joint_states, publish COUNT JointState samples stamped
         k ms (k = 0..COUNT-1) with NAMES (comma-separated) and POSITIONS (comma-separated
         floats, nan accepted; the velocities the same), 1 ms apart; count the
         /rpr/effort_command answers; print "foreign: sent COUNT" once sent and
         "foreign: ANSWERS answers" at the end
"""
import sys
import time
from pathlib import Path

from rclpy.node import Node

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import messages, process, qos


class Foreign(Node):
    def __init__(self, argv: list[str]) -> None:
        super().__init__("foreign")
        self.kind, self.answers = argv[0], 0
        if self.kind == "changes":
            topic = topics.TRAJECTORY_CHANGES
            self.pub = self.create_publisher(messages.message_type(topic), topic.relative,
                                             qos.publisher(topic))
            self.pub.publish(messages.message_type(topic)(data=Path(argv[1]).read_text()))
            return
        names, values, self.count = argv[1].split(","), argv[2].split(","), int(argv[3])
        topic = topics.JOINT_STATES
        self.pub = self.create_publisher(messages.message_type(topic), topic.relative,
                                         qos.publisher(topic))
        self.msg = messages.new(topic, names)
        self.values = [float(v) for v in values]
        self.create_subscription(messages.message_type(topics.EFFORT_COMMAND),
                                 topics.EFFORT_COMMAND.relative, self._on_answer,
                                 qos.subscriber(topics.EFFORT_COMMAND))

    def _on_answer(self, msg) -> None:
        self.answers += 1

    def run(self, stop, spinner) -> None:
        spinner.start()
        if self.kind == "joints":
            process.wait_for_subscribers(self, self.pub, 1, stop)
            time.sleep(0.5)  # the reader's other subscriptions match too
            for k in range(self.count):
                if stop.requested:
                    break
                self.pub.publish(messages.set_joint_state(self.msg, k * 1_000_000, self.values,
                                                          self.values))
                time.sleep(0.001)
            print(f"foreign: sent {self.count}", file=sys.stderr, flush=True)
        spinner.until(stop)

    def close(self) -> None:
        if self.kind == "joints":
            print(f"foreign: {self.answers} answers", file=sys.stderr, flush=True)
        self.destroy_node()


def main() -> int:
    argv = sys.argv[1:]
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    return process.run("foreign", lambda: Foreign(own), argv)


if __name__ == "__main__":
    sys.exit(main())
