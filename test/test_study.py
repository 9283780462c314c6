"""The paper's study with the default parameters (shared/PARAMETERS.md)."""
import numpy as np
import pytest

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


@pytest.mark.parametrize("method", ["dop853", "radau"])
def test_study_figures_hold_to_four_digits_with_either_method(results, method):
    # Each integrator at its default tolerances gives every figure of the study table to 4
    # significant digits of the same study run at rtol = 1e-12 (the deviation errors are
    # ~1e-10 m on figures of ~10 mm, so the digits cannot move unless a default breaks).
    # The closure residual is rounding noise (1e-16 m), not a study figure.
    tight = paper.run(overrides={"solver.method": "dop853", "solver.rtol": 1e-12,
                                 "solver.atol": 1e-14})
    ours = results if method == "dop853" else paper.run(overrides={"solver.method": method})
    for name, row in tight.items():
        for key, value in row.items():
            values = value if isinstance(value, list) else [value]
            if key == "max_constraint_residual_m" or not isinstance(values[0], float):
                continue
            for got, want in zip(np.ravel(ours[name][key]), values):
                assert float(f"{got:.4g}") == float(f"{want:.4g}"), (name, key)
