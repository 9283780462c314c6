"""The paper's study with the default parameters (shared/PARAMETERS.md)."""
import numpy as np
import pytest

from rpr_flex_ros import accuracy
from rpr_flex_ros.model import _clib, params
from rpr_flex_ros.study import paper


@pytest.fixture(scope="module")
def results():
    return paper.run()


def test_calibrated_maxima_match_the_paper(results):
    # d and m_p were calibrated (PARAMETERS.md) so that a correct implementation of the
    # paper's model gives 8.474 mm and 10.003 mm: four significant digits = +-0.0005 mm.
    assert results["1rpr"]["max_deviation_mm"] == pytest.approx(8.474, abs=5e-4)
    assert results["3rpr"]["max_deviation_mm"] == pytest.approx(10.003, abs=5e-4)


def test_ordering_serial_is_most_accurate(results):
    # Section 6: 3-RPR > 2-RPR > 1-RPR in maximum deviation and link-1 tip deflection.
    for key in ("max_deviation_mm", "max_tip_deflection_mm"):
        assert results["3rpr"][key] > results["2rpr"][key] > results["1rpr"][key]


def test_deviation_is_the_driven_link_tip_deflection(results):
    # With rho_1, theta_1, phi_p prescribed, |P - P_des| = |w_1(l)| exactly (closure Eq 18-19).
    for r in results.values():
        assert r["max_deviation_mm"] == pytest.approx(r["max_tip_deflection_mm"], rel=1e-9)


def test_closure_residual_below_bound(results):
    for r in results.values():
        assert r["max_constraint_residual_m"] < 1e-9


@pytest.mark.parametrize("method", list(_clib.METHODS))
def test_study_figures_hold_the_error_budget_with_every_method(results, method):
    # Each integrator at its default tolerances gives the study table of the same study run
    # at rtol = 1e-12 within the error budget (rpr_flex_ros.accuracy): the deviations and tip
    # deflections (mm) to the deviation budget of the paper's window, 1e-7 m (the fourth
    # decimal of a mm the paper reports), the peak loads to 0.1 % of their peak (the budget's
    # floor; its model-change part would allow more). Observed: deviations within 2e-8 mm,
    # loads within 8e-5 of their peak (radau's peak phi_p torque, 5.5e-4 N m of 7.26).
    # The closure residual is rounding noise (1e-16 m), not a study figure.
    tight = paper.run(overrides={"solver.method": "dop853", "solver.rtol": 1e-12,
                                 "solver.atol": 1e-14})
    ours = results if method == params.DEFAULT_METHOD[0] else paper.run(
        overrides={"solver.method": method})
    deviation_mm = 1e3 * accuracy.DEVIATION_BUDGET[0.1]
    for name, row in tight.items():
        for key, value in row.items():
            values = value if isinstance(value, list) else [value]
            if key == "max_constraint_residual_m" or not isinstance(values[0], float):
                continue
            bound = (deviation_mm if key.endswith("_mm")
                     else accuracy.PEAK_FRACTION * max(abs(v) for v in values))
            for got, want in zip(np.ravel(ours[name][key]), values):
                assert abs(got - want) <= bound, (name, key, got, want)
