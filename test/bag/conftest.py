"""Fixtures of the bag tests: recorder_node and the test publisher as real processes on a
domain of their own (the one harness, test/integration/harness.py)."""
import sys
from pathlib import Path

import pytest

from integration.harness import Launcher

sys.path.insert(0, str(Path(__file__).parent))  # publisher.py and synthetic.py beside the tests
from publisher import RECORDED  # noqa: E402


class Recording:
    """recorder(output, ...) and publisher(count) on one Launcher's domain."""

    def __init__(self, launcher: Launcher) -> None:
        self.launcher = launcher
        self.start = launcher.start

    def recorder(self, output, topics=RECORDED, **params):
        return self.start("recorder_node", output=str(output), topics=list(topics),
                          **{k: str(v) for k, v in params.items()})

    def publisher(self, count, rate=1000.0):
        return self.start("publisher", str(count), str(rate))


@pytest.fixture
def procs(tmp_path):
    launcher = Launcher(tmp_path / "roslog")
    yield Recording(launcher)
    launcher.close()

