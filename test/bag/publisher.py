"""Test publisher (a real rclpy process): COUNT samples at RATE Hz of sim time on /clock,
/rpr/platform_pose and /rpr/joint_states, stamped k / RATE; starts once /rpr/platform_pose
has a subscriber (the recorder's gate). Prints "started", then, once every subscriber has
acknowledged every sample (reliable QoS), the number of samples sent; on stderr."""
import sys
import time

import rclpy
from rclpy.duration import Duration
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import qos

RECORDED = [topics.CLOCK.name, topics.PLATFORM_POSE.name, topics.JOINT_STATES.name]  # sent here
ACK_TIMEOUT = 30.0  # s: a hang guard for a loaded machine, not a measurement


def main():
    count, rate = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("test_publisher")
    clock, pose, joints = (node.create_publisher(kind, t.name, qos.publisher(t)) for kind, t in
                           ((Clock, topics.CLOCK), (PoseStamped, topics.PLATFORM_POSE),
                            (JointState, topics.JOINT_STATES)))
    deadline = time.monotonic() + 30
    while pose.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            sys.exit("no subscriber on the gate topic within 30 s")
        time.sleep(0.01)
    print("started", file=sys.stderr, flush=True)
    start = time.monotonic()
    for k in range(count):
        stamp = rclpy.time.Time(nanoseconds=round(k * 1e9 / rate)).to_msg()
        clock.publish(Clock(clock=stamp))
        p = PoseStamped()
        p.header.stamp, p.header.frame_id = stamp, topics.BASE_FRAME
        p.pose.position.x = 1e-3 * k
        pose.publish(p)
        j = JointState(name=["rho_1", "theta_1"], position=[float(k), -float(k)])
        j.header.stamp = stamp
        joints.publish(j)
        time.sleep(max(0.0, start + (k + 1) / rate - time.monotonic()))
    # the participant must not go away before reliable delivery is done
    if not all(p.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT)) for p in (clock, pose, joints)):
        sys.exit(f"samples not acknowledged within {ACK_TIMEOUT} s")
    print(count, file=sys.stderr, flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
