"""Fixtures of the bag tests: a private localhost ROS domain and real node processes."""
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from rpr_flex_ros.ros_env import ros_env as environment

HERE = Path(__file__).parent
PUBLISHER = HERE / "publisher.py"
RECORDED = ["/clock", "/rpr/platform_pose", "/rpr/joint_states"]  # what publisher.py sends


@pytest.fixture
def ros_env(tmp_path):
    """A private domain per test (the demo's environment)."""
    return environment(random.randint(1, 232), tmp_path / "roslog")


class Procs:
    """Processes of one test; whatever is still running at the end gets SIGINT, then SIGKILL."""

    def __init__(self, env):
        self.env, self.all = env, []

    def start(self, *args, **kw):
        p = subprocess.Popen([sys.executable, *map(str, args)], env=self.env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
        self.all.append(p)
        return p

    def recorder(self, output, topics=RECORDED, **params):
        args = ["-m", "rpr_flex_ros.nodes.start", "recorder", "--ros-args", "-p", f"output:={output}",
                "-p", f"topics:=[{','.join(topics)}]"]
        for k, v in params.items():
            args += ["-p", f"{k}:={v}"]
        return self.start(*args)

    def publisher(self, count, rate=1000.0):
        return self.start(PUBLISHER, count, rate)

    @staticmethod
    def interrupt(p, timeout=20):
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=timeout)
        return p.returncode, out, err

    def close(self):
        for p in self.all:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


@pytest.fixture
def procs(ros_env):
    p = Procs(ros_env)
    yield p
    p.close()


sys.path.insert(0, str(HERE))  # synthetic.py and publisher.py beside the tests
