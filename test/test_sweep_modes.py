"""Natural frequencies of the linearised model against the cantilever with a tip mass."""
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from rpr_flex_ros import cli
from rpr_flex_ros.model import params
from rpr_flex_ros.model.minimal import natural_frequencies


def cantilever_tip_mass(m: params.Manipulator, count: int = 3) -> list[float]:
    """Roots of 1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0, mu = m_p / m,
    as f = b^2 sqrt(EI / (rho_A l^4)) / 2 pi (Hz)."""
    link, mu = m.link, m.platform.mass / m.link.mass

    def f(b):
        return 1 + math.cos(b) * math.cosh(b) + mu * b * (
            math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b))

    grid = np.linspace(0.05, 15.0, 3000)
    roots = [brentq(f, a, b, xtol=1e-14) for a, b in zip(grid, grid[1:]) if f(a) * f(b) < 0]
    scale = math.sqrt(link.bending_stiffness / (link.mass_per_length * link.length ** 4))
    return [b * b * scale / (2 * math.pi) for b in roots[:count]]


@pytest.mark.parametrize("mass", [1e-6, 0.05, 0.5094586, 2.0])
def test_1rpr_locked_is_a_cantilever_with_tip_mass(mass):
    # rho_1, theta_1, phi_p locked: the platform is a point mass at the link tip (pinned at
    # C_1, not turning). Rayleigh-Ritz with r = 6 assumed modes: upper bounds, first mode
    # within 2e-4, second 2e-3, third 5e-3 (measured 9e-5, 9e-4, 3.1e-3 at the heaviest),
    # and each r = 6 bound below its r = 3 bound (convergence from above).
    exact = cantilever_tip_mass(params.load("1rpr", {"platform.mass": mass}))
    six = natural_frequencies(params.load("1rpr", {"platform.mass": mass}, modes=6))[:3]
    three = natural_frequencies(params.load("1rpr", {"platform.mass": mass}, modes=3))[:3]
    for k, limit in enumerate((2e-4, 2e-3, 5e-3)):
        assert 0 <= (six[k] - exact[k]) / exact[k] < limit
        assert six[k] <= three[k] * (1 + 1e-12)


def test_default_1rpr_first_frequency_is_about_26_hz():
    # PARAMETERS.md: the 1-RPR link carrying the platform, about 26 Hz (25.857 Hz exactly).
    assert cantilever_tip_mass(params.load("1rpr"))[0] == pytest.approx(25.857, abs=1e-3)
    assert natural_frequencies(params.load("1rpr"))[0] == pytest.approx(25.857, rel=1e-3)


def test_modes_command_prints_the_model_frequencies(capsys):
    # The command is a view of natural_frequencies: same numbers at the same pose.
    pose = [-0.03, 0.01, math.pi / 4]
    assert cli.main(["modes", "-m", "3rpr", "--pose", *map(str, pose), "--format", "json"]) == 0
    got = json.loads(capsys.readouterr().out)["frequencies_Hz"]
    want = natural_frequencies(params.load("3rpr"), pose)
    assert got == pytest.approx(list(want), rel=1e-15)
    assert 20.0 < got[0] < 25.0  # below the 1-RPR's 25.9 Hz: two more links load the platform
