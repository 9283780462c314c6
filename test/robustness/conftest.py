"""Fixtures of the robustness tests (issue 11): hostile inputs, damaged bags, outputs that
must not damage what is there. The synthetic bag writer lives beside the bag tests."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "bag"))

import synthetic  # noqa: E402
from rpr_flex_ros.model import params  # noqa: E402
from rpr_flex_ros.model.solver import simulate  # noqa: E402


def pytest_collection_modifyitems(items):
    """Each hostile-input case starts a process of its own (hundreds of them, ~2 of the quick
    tier's 3 minutes): the whole suite runs them, `make test-quick` leaves them out."""
    here = Path(__file__).parent
    for item in items:
        if here in Path(item.fspath).parents:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def offline_1rpr():
    m = params.load("1rpr")
    return simulate(m, m.study.window, rate=1000.0)


@pytest.fixture(scope="session")
def good_bag(tmp_path_factory, offline_1rpr):
    """A 1-RPR bag of several small chunks (zstd), as the recorder writes them."""
    path = tmp_path_factory.mktemp("bags") / "1rpr.mcap"
    synthetic.write(path, offline_1rpr, "1rpr", chunk_size=8192)
    return path


@pytest.fixture
def one_line(capsys):
    """-> the single stderr line of a failed command (asserts there is exactly one)."""
    def get() -> str:
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        return err[0]
    return get
