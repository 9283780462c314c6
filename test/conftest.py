"""Shared fixtures: a ROS domain per test, the default manipulators, and a circle that pushes
chain 2 out."""
import numpy as np
import pytest
from scipy.optimize import brentq

from rpr_flex_ros.model import params
from rpr_flex_ros.model.kinematics import rigid_ik
from rpr_flex_ros.model.trajectory import reference
from rpr_flex_ros.ros_env import Domain


# Folders whose every test starts real ROS processes (the markers: setup.cfg)
ROS_FOLDERS = ("integration", "jazzy")


def pytest_collection_modifyitems(items):
    """Mark every test of ROS_FOLDERS `ros` (elsewhere a module or test says it itself)."""
    for item in items:
        if item.path.parent.name in ROS_FOLDERS:
            item.add_marker(pytest.mark.ros)


@pytest.fixture(autouse=True)
def ros_domain(monkeypatch):
    """A ROS domain of this test's own (ros_env.Domain: no other process on the machine
    holds it) as ROS_DOMAIN_ID, released after the test: every ros_env() of the test and
    rclpy in this process use it (a Launcher claims one of its own)."""
    domain = Domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain.id))
    yield domain.id
    domain.release()


@pytest.fixture(scope="session", params=params.MANIPULATORS)
def any_manipulator(request):
    return params.load(request.param)


@pytest.fixture(scope="session")
def stroke_exit_centre():
    """2-RPR circle centre at which the rigid IK keeps chain 2 just 0.05 mm inside rho = l
    over the first revolution: the flexible motion then pushes it out."""
    t = np.linspace(0, 0.1, 2001)

    def margin(dx):
        m = params.load("2rpr", {"trajectory.centre": [-0.03 + dx, dx]})
        return m.link.length - rigid_ik(m, reference(m, t).pos)[0][:, 1].max() - 5e-5
    dx = brentq(margin, -0.2, 0.0)
    return [-0.03 + dx, dx]


@pytest.fixture(scope="session")
def reference_run():
    """reference_run(name, duration): the DOP853 rtol = 1e-12 run of a default manipulator
    at 1 kHz, computed once per session for the longest duration asked (a shorter one is its
    first rows: same grid, same start, and each interval depends only on the past)."""
    from rpr_flex_ros.model import solver
    cache = {}

    def run(name: str, duration: float):
        if name not in cache or cache[name].t[-1] < duration - 1e-12:
            m = params.load(name, {"solver.method": "dop853", "solver.rtol": 1e-12,
                                   "solver.atol": 1e-14})
            cache[name] = solver.simulate(m, duration, 1000.0)
        return cache[name].window(duration)
    return run
