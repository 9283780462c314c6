"""Test subscriber in its own process: records every message of the given topics as raw CDR.

Usage: probe.py OUT.pkl TOPIC=COUNT ... [--ros-args -r __ns:=/NS]; topics are contract names
(/rpr/...), subscribed relative (in NS with a namespace); prints "probe: 100 messages on TOPIC" once. The subscription to /rpr/platform_pose (which the
simulator's wait_for_subscribers watches) is created last, after the others. Stops when every
topic has its COUNT (0 = no limit) or on SIGTERM / SIGINT (after taking what is queued),
then pickles
{"messages": {topic: [bytes]}, "types": {topic: [type names]}} to OUT.pkl. Raw callbacks
(no deserialisation) keep up with ~5 k messages/s here, several times what a deserialising
subscriber does.
"""
import pickle
import sys
import time

from rclpy.node import Node

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import messages, process, qos


MILESTONE = 100    # messages on a topic: reported once on stderr, a point tests can await
DRAIN_IDLE = 0.5   # s without a message that ends the final draining


class Probe(Node):
    def __init__(self, wanted: dict[str, int]) -> None:
        super().__init__("probe")
        self.wanted = wanted
        self.got = {name: [] for name in wanted}
        order = sorted(wanted, key=lambda name: name == topics.PLATFORM_POSE.name)
        for name in order:
            t = topics.BY_NAME[name]
            self.create_subscription(messages.message_type(t), t.relative,
                                     self.got[name].append, qos.subscriber(t), raw=True)
        print("probe: subscribed", file=sys.stderr, flush=True)

    def done(self) -> bool:
        limited = [(n, c) for n, c in self.wanted.items() if c]
        return bool(limited) and all(len(self.got[n]) >= c for n, c in limited)

    def total(self) -> int:
        return sum(len(v) for v in self.got.values())

    def run(self, stop, spinner) -> None:
        spinner.start()
        milestone = {name: False for name in self.got}
        while not stop.requested and not self.done():
            spinner.check()
            time.sleep(process.POLL)
            for name, reached in milestone.items():
                if not reached and len(self.got[name]) >= MILESTONE:
                    milestone[name] = True
                    print(f"probe: {MILESTONE} messages on {name}", file=sys.stderr, flush=True)
        before = -1
        while before != self.total():  # stopped: take what is still queued, until idle
            before = self.total()
            time.sleep(DRAIN_IDLE)

    def close(self) -> None:
        types = {n: list(t) for n, t in self.get_topic_names_and_types()}
        with open(sys.argv[1], "wb") as f:
            pickle.dump({"messages": self.got, "types": types}, f)
        self.destroy_node()


if __name__ == "__main__":
    own = sys.argv[2:sys.argv.index("--ros-args")] if "--ros-args" in sys.argv else sys.argv[2:]
    wanted = {name: int(count) for name, _, count in (a.rpartition("=") for a in own)}
    sys.exit(process.run("probe", lambda: Probe(wanted)))
