"""The paper's study with the default parameters (shared/PARAMETERS.md)."""
import pytest

from rpr_flex_ros import study


@pytest.fixture(scope="module")
def results():
    return study.run()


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
