"""Shared fixtures: the default manipulators."""
import pytest

from rpr_flex_ros.model import params


@pytest.fixture(scope="session", params=params.MANIPULATORS)
def any_manipulator(request):
    return params.load(request.param)
