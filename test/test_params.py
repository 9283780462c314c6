"""Parameters: the defaults of shared/PARAMETERS.md, validation, overrides, user files."""
import math

import pytest
import yaml

from rpr_flex_ros import schema
from rpr_flex_ros.errors import ParameterError
from rpr_flex_ros.model import params


def test_defaults_reproduce_the_derived_values_of_parameters_md(any_manipulator):
    m = any_manipulator
    # PARAMETERS.md prints m = 0.0437618 kg and EI = 36.5840 N m^2 (6 significant digits).
    assert m.link.mass == pytest.approx(0.0437618, rel=1e-6)
    assert m.link.bending_stiffness == pytest.approx(36.5840, rel=2e-6)
    assert m.platform.attachment_radius == pytest.approx(0.1 / math.sqrt(3), rel=1e-15)
    # base joints on the circumcircle of the side-0.6 m triangle
    for ch in m.chains:
        assert math.hypot(*ch.base_joint) == pytest.approx(0.6 / math.sqrt(3), rel=1e-15)
    assert m.trajectory.centre_xy == (-0.03, 0.0)  # Eq 22: x = R cos - R


def test_chain_counts():
    assert [params.load(name).n for name in params.MANIPULATORS] == [1, 2, 3]


@pytest.mark.parametrize("override, message", [
    ({"link.diamter": 0.01}, "unknown key 'link.diamter'"),
    ({"link.length": "long"}, "link.length: expected a number"),
    ({"link.length": 0.0}, "link.length = 0.0 m is out of range: must be > 0 m"),
    ({"link.youngs_modulus": -1.0}, "link.youngs_modulus = -1.0 Pa is out of range"),
    ({"model.modes": 7}, "model.modes = 7 is out of range: must be <= 6"),
    ({"model.modes": -1}, "model.modes = -1 is out of range: must be >= 0"),
    ({"actuation.mode": "torque"}, "actuation.mode = 'torque' is not one of: prescribed, effort"),
    ({"actuation.limits": [1.0, 0.0, 1.0]}, "actuation.limits[1] = 0.0 N"),
    ({"actuation.limits": [1.0]}, "actuation.limits: expected 3 values"),
    ({"actuation.joints": []}, "actuation.joints: at least one value is needed"),
    ({"model.modes": 2.5}, "model.modes: expected an integer"),
    ({"platform.mass": 0.0}, "platform.mass = 0.0 kg is out of range: must be > 0 kg"),
    ({"trajectory.centre": [0.0]}, "trajectory.centre: expected 2 values, got 1"),
    ({"model.axial_velocity_term": "yes"}, "expected true or false"),
    ({"driven_chain": 4}, "driven_chain = 4 is out of range: must be 1..3"),
])
def test_bad_values_name_the_value_and_the_limit(override, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace("[", r"\[")):
        params.load("3rpr", override)


def test_overrides_change_exactly_the_named_value():
    base = params.load("2rpr")
    m = params.load("2rpr", {"link.diameter": 0.006, "trajectory.frequency": 5})
    assert m.link.diameter == 0.006 and m.trajectory.frequency == 5.0
    assert m.replace(link=base.link, trajectory=base.trajectory) == base


def test_parse_override_reads_yaml_values():
    assert schema.parse_override("trajectory.centre=[0.01, -0.02]") == (
        "trajectory.centre", [0.01, -0.02])
    assert schema.parse_override("link.youngs_modulus=70e9") == ("link.youngs_modulus", "70e9")
    # YAML 1.1 reads 70e9 as a string; the loader accepts numeric strings as numbers
    assert params.load("1rpr", {"link.youngs_modulus": "70e9"}).link.youngs_modulus == 70e9
    with pytest.raises(ParameterError, match="expected KEY=VALUE"):
        schema.parse_override("link.diameter")


def test_user_yaml_file(tmp_path):
    data = params.load("3rpr").to_dict()
    data["name"] = "my 3-RPR"
    data["platform"]["mass"] = 0.75
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(data))
    m = params.load(str(path))
    assert m.name == "my 3-RPR" and m.platform.mass == 0.75 and m.n == 3
    data["platform"]["colour"] = "red"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ParameterError, match="unknown key 'platform.colour'"):
        params.load(str(path))


def test_missing_file_is_a_clear_error():
    with pytest.raises(ParameterError, match="neither one of 1rpr, 2rpr, 3rpr, 3rpr_prismatic nor an existing file"):
        params.load("/nonexistent/robot.yaml")


def test_solver_method_and_its_default_tolerances():
    # Unset rtol / atol take the method's defaults for the damping regime; set ones win; auto
    # picks the method by the damping; an unknown method is one clear line naming the value
    # and the choices.
    for method, (undamped, damped) in params.METHOD_TOLERANCES.items():
        m = params.load("3rpr", {"solver.method": method})
        assert m.solver.rtol is None and m.solver.settings(0.0) == (method, *undamped)
        assert m.solver.settings(params.DAMPED_FROM) == (method, *damped)
    m = params.load("3rpr", {"solver.method": "radau", "solver.rtol": 1e-9})
    assert m.solver.settings(0.0) == ("radau", 1e-9, params.METHOD_TOLERANCES["radau"][0][1])
    auto = params.load("3rpr").solver
    assert auto.method == "auto"
    assert auto.settings(0.0)[0] == params.DEFAULT_METHOD[0]
    assert auto.settings(0.01)[0] == params.DEFAULT_METHOD[1]
    with pytest.raises(ParameterError, match=r"solver.method = 'rk4' is not one of: auto, "
                                             r"dop853, radau"):
        params.load("3rpr", {"solver.method": "rk4"})
