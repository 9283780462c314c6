"""The schema module: one set of validators for every settings class (manipulator, gains,
sweep SPEC) and for the command line's ranges."""
import argparse
import dataclasses
import typing

import pytest

from rpr_flex_ros import schema
from rpr_flex_ros.commands.argtypes import number
from rpr_flex_ros.errors import ParameterError
from rpr_flex_ros.schema import field


@dataclasses.dataclass(frozen=True)
class Inner:
    """A nested section."""
    gap: float = field("m", "a gap", 0.0, lo_open=True, default=1.0)


@dataclasses.dataclass(frozen=True)
class Outer:
    """A settings class with one of each kind of field."""
    count: int = field("-", "a count", 1, 9)
    kind: str = field("-", "a kind", default="a", choices=("a", "b"))
    limits: typing.Optional[tuple[float, ...]] = field("N", "per item", 0.0, 5.0, default=None,
                                                       nonempty=True)
    inner: Inner = field("-", "a section", default=Inner())


@pytest.mark.parametrize("data, message", [
    ({}, "missing key 'count'"),
    ({"count": 0}, "count = 0 is out of range: must be >= 1"),
    ({"count": True}, "count: expected an integer, got True"),
    ({"count": 2, "kind": "c"}, "kind = 'c' is not one of: a, b"),
    ({"count": 2, "limits": [1.0, 6.0]}, "limits[1] = 6.0 N is out of range: must be <= 5 N"),
    ({"count": 2, "limits": []}, "limits: at least one value is needed (or null)"),
    ({"count": 2, "inner": {"gap": 0.0}}, "inner.gap = 0.0 m is out of range: must be > 0 m"),
    ({"count": 2, "inner": {"gap": float("nan")}}, "inner.gap: expected a finite number, got nan"),
    ({"count": 2, "inner": 3}, "inner: expected a mapping, got 3"),
    ({"count": 2, "other": 1}, "unknown key 'other' (known: count, inner, kind, limits)"),
])
def test_build_names_the_key_the_value_and_the_limit(data, message):
    with pytest.raises(ParameterError) as err:
        schema.build(Outer, data)
    assert str(err.value) == message


def test_build_converts_and_keeps_defaults():
    got = schema.build(Outer, {"count": 3, "limits": [1, "2.5"], "inner": {}})
    assert got == Outer(3, "a", (1.0, 2.5), Inner(1.0))
    assert schema.plain(got) == {"count": 3, "kind": "a", "limits": [1.0, 2.5],
                                 "inner": {"gap": 1.0}}


def test_overrides_and_replace_check_like_build():
    data = schema.apply_overrides(Outer, {"count": 2}, {"inner.gap": 0.5, "kind": "b"})
    assert data == {"count": 2, "inner": {"gap": 0.5}, "kind": "b"}
    with pytest.raises(ParameterError, match="unknown key 'inner.gp' in override"):
        schema.apply_overrides(Outer, {}, {"inner.gp": 1})
    with pytest.raises(ParameterError, match="'inner' is 3 in the file, not a mapping"):
        schema.apply_overrides(Outer, {"inner": 3}, {"inner.gap": 1})
    assert schema.replace(Inner(), "inner", gap=2.0) == Inner(2.0)
    with pytest.raises(ParameterError, match=r"inner.gap = -1.0 m is out of range"):
        schema.replace(Inner(), "inner", gap=-1.0)
    f, tp = schema.lookup(Outer, "inner.gap")
    assert (f.metadata["unit"], f.metadata["lo"], tp) == ("m", 0.0, float)


def test_the_command_line_and_the_files_share_the_range_message():
    # argparse's option and a settings field with the same limit say the same words
    with pytest.raises(argparse.ArgumentTypeError) as cli:
        number(0.0, lo_open=True, unit="m")("0")
    with pytest.raises(ParameterError) as file:
        schema.build(Inner, {"gap": 0})
    assert str(cli.value) == "0 m is out of range: must be > 0 m"
    assert str(file.value) == "gap = 0.0 m is out of range: must be > 0 m"
