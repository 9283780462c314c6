"""Sampled closed loop on undamped links: at the study's 1 kHz control rate law pd makes the
3-RPR's link modes grow (they lie above the 500 Hz Nyquist frequency of the zero-order hold,
and without damping nothing takes out the energy the held efforts pump in); a 10 kHz rate or
1 % modal damping keeps the same loop stable. Growth is measured as the ratio of the largest
modal coordinate over two half-second windows after the reference has come to rest (stop at
0.2 s over 0.05 s): a decaying loop gives a ratio well below 1, a growing one well above."""
import numpy as np
import pytest

from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params

pytestmark = pytest.mark.slow  # closed loops over whole seconds, up to 10 kHz


def modal_growth(rate: float, **extra) -> float:
    m = params.load("3rpr", {"actuation.mode": "effort", "trajectory.stop_time": 0.2,
                             **extra})
    res = closed_loop(m, "pd", 2.0, rate)
    eta = np.abs(np.asarray(res.x)[:, -m.n * m.r:])
    early, late = (res.t >= 0.5) & (res.t < 1.0), (res.t >= 1.5) & (res.t < 2.0)
    return float(eta[late].max() / eta[early].max())


def test_undamped_links_at_1_khz_grow():
    # measured 6.6 (amplitude x2.6 per 0.5 s; chain 1 leaves its stroke at t = 4.6 s)
    assert modal_growth(1000.0) > 3.0


@pytest.mark.parametrize("rate, extra", [(10000.0, {}), (1000.0, {"model.damping_ratio": 0.01})],
                         ids=["10kHz", "1kHz-damped"])
def test_a_faster_loop_or_damping_keeps_it_stable(rate, extra):
    # measured 0.005 (10 kHz) and 1.3e-4 (zeta 0.01)
    assert modal_growth(rate, **extra) < 0.5
