"""The Spinner's close() returns only when no callback of a multi-threaded executor is still
running: rclpy 7.1's Executor.shutdown skips that wait, and a callback that outlives it uses
an entity the node's close() destroyed. The node here has one timer whose callback sleeps
0.3 s and then publishes; close() is called as soon as it has begun."""
import re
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


def stderr_lines(script: str, tmp_path) -> list[str]:
    """Run script in a process of its own; its stderr lines (it must exit 0)."""
    done = subprocess.run([sys.executable, "-c", script], env=ros_env(log_dir=tmp_path),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stderr.strip().splitlines()


def test_close_waits_for_the_running_callback(tmp_path):
    # the callback running at close() finished with its publish, before the node was gone
    assert stderr_lines(SCRIPT, tmp_path) == ["published 1"]


QUEUED = """
import sys, threading, time
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rpr_flex_ros.nodes.process import Spinner

rclpy.init()
node = Node("spinner_close_queue")
running = threading.Event()

def slow():  # each holds one of the pool's two threads
    running.set()
    time.sleep(0.3)

group = ReentrantCallbackGroup()
for _ in range(2):
    node.create_timer(0.05, slow, callback_group=group)
# dispatched meanwhile (reentrant, as the simulator's services): queued behind slow()
node.create_timer(0.001, lambda: None, callback_group=ReentrantCallbackGroup())
node.executor_class = lambda: MultiThreadedExecutor(num_threads=2)
spinner = Spinner(node)
spinner.start()
if not running.wait(30):
    sys.exit("the timer never fired")
time.sleep(0.1)
executor = spinner.executor
queued = executor._executor._work_queue.qsize()
spinner.close()
failed = [repr(f.exception()) for f in executor._futures if f.exception() is not None]
node.destroy_node()
rclpy.try_shutdown()
print(f"queued {queued}, failed {failed}", file=sys.stderr)
"""


def test_close_runs_the_queued_callbacks_before_the_executor_is_gone(tmp_path):
    # A callback dispatched to the pool but not yet run at close() triggers the executor's
    # guard condition when it runs; rclpy 7.1's shutdown destroys that guard: closed in the
    # wrong order, the run ends "The following exception was never retrieved: cannot use
    # Destroyable because destruction was requested" (10 of 57 simulator logs, issue 17).
    last = stderr_lines(QUEUED, tmp_path)[-1]
    assert re.fullmatch(r"queued [1-9]\d*, failed \[\]", last), last
