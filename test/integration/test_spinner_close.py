"""The Spinner's close() returns only when no callback of a multi-threaded executor is still
running: rclpy 7.1's Executor.shutdown skips that wait, and a callback that outlives it uses
an entity the node's close() destroyed. The node here has one timer whose callback sleeps
0.3 s and then publishes; close() is called as soon as it has begun."""
import subprocess
import sys

from rpr_flex_ros.ros_env import ros_env

SCRIPT = """
import gc, sys, threading, time
import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import UInt8
from rpr_flex_ros.nodes.process import Spinner

rclpy.init()
node = Node("spinner_close_probe")
pub = node.create_publisher(UInt8, "spinner_close_probe", 10)
published, running = [], threading.Event()

def slow():
    running.set()
    time.sleep(0.3)
    pub.publish(UInt8(data=1))
    published.append(1)

node.create_timer(0.05, slow)
node.executor_class = lambda: MultiThreadedExecutor(num_threads=2)
spinner = Spinner(node)
spinner.start()
if not running.wait(30):
    sys.exit("the timer never fired")
spinner.close()  # the callback has 0.3 s of sleep before its publish
node.destroy_node()
gc.collect()
rclpy.try_shutdown()
print(f"published {len(published)}", file=sys.stderr)
"""


def test_close_waits_for_the_running_callback(tmp_path):
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=ros_env(log_dir=tmp_path),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    # the callback running at close() finished with its publish, before the node was gone
    assert done.stderr.strip().splitlines() == ["published 1"], done.stderr
