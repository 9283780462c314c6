"""Shared fixtures: the default manipulators, and a circle that pushes chain 2 out."""
import numpy as np
import pytest
from scipy.optimize import brentq

from rpr_flex_ros.model import params
from rpr_flex_ros.model.kinematics import rigid_ik
from rpr_flex_ros.model.trajectory import reference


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
