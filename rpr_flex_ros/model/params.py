"""Typed, validated manipulator parameters (SI units), loaded from YAML with dotted overrides.

The defaults live in msg_config/manipulators/{1rpr,2rpr,3rpr}.yaml (reconstruction of the
paper's lost Table 1, see docs). Every field carries its unit and range in its metadata,
so validation, error messages and documentation come from one place.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import math
import os
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path

from .. import inputs
from ..errors import ParameterError, quote

MANIPULATORS = ("1rpr", "2rpr", "3rpr")  # the paper's study set (compare and demo iterate it)
NAMED = MANIPULATORS + ("3rpr_prismatic",)  # every name accepted wherever a manipulator is
ACTUATION_MODES = ("prescribed", "effort")
INITIAL_STATES = ("trajectory", "rest")


def _p(unit: str, doc: str, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, default=dataclasses.MISSING, choices: tuple | None = None):
    """A field with its unit, description and closed/open lower bound and closed upper bound
    (or, for a string, its allowed values)."""
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open,
            "choices": choices}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Link:
    """Flexible intermediate link B_iC_i: a solid round Euler-Bernoulli rod (clamped-free)."""
    length: float = _p("m", "link length l", 0.0, lo_open=True)
    diameter: float = _p("m", "rod diameter d", 0.0, lo_open=True)
    youngs_modulus: float = _p("Pa", "Young's modulus E", 0.0, lo_open=True)
    density: float = _p("kg/m^3", "material density", 0.0, lo_open=True)

    @property
    def area(self) -> float:
        return math.pi * self.diameter ** 2 / 4.0

    @property
    def mass_per_length(self) -> float:
        """rho_A of Eq (12), kg/m."""
        return self.density * self.area

    @property
    def mass(self) -> float:
        """m = rho_A l, kg."""
        return self.mass_per_length * self.length

    @property
    def bending_stiffness(self) -> float:
        """EI = E pi d^4 / 64, N m^2."""
        return self.youngs_modulus * math.pi * self.diameter ** 4 / 64.0


@dataclass(frozen=True)
class Cylinder:
    """Rigid revolving cylinder A_iB_i (Eq 11)."""
    inertia: float = _p("kg m^2", "moment of inertia I_c about A_i", 0.0)


@dataclass(frozen=True)
class Platform:
    """Rigid moving platform C_1C_2C_3: equilateral, side b, centre P (end-effector)."""
    side: float = _p("m", "side b; attachment radius r_PC = b/sqrt(3)", 0.0, lo_open=True)
    mass: float = _p("kg", "platform mass m_p", 0.0, lo_open=True)
    inertia: float = _p("kg m^2", "moment of inertia I_p about P", 0.0, lo_open=True)

    @property
    def attachment_radius(self) -> float:
        return self.side / math.sqrt(3.0)


@dataclass(frozen=True)
class Chain:
    """One RPR chain: base joint A_i and the angle phi_i of r_PC_i in the platform frame."""
    base_joint: tuple[float, float] = _p("m", "position (X_Ai, Y_Ai) of the base joint A_i")
    attachment_angle: float = _p("rad", "angle phi_i of P->C_i in the platform frame")


@dataclass(frozen=True)
class Trajectory:
    """Desired platform motion, Eq (22): a circle at constant orientation."""
    radius: float = _p("m", "circle radius R", 0.0)
    frequency: float = _p("Hz", "revolutions per second f (0 holds the start pose)", 0.0)
    orientation: float = _p("rad", "constant platform angle phi_p", -math.pi, math.pi)
    centre: typing.Optional[tuple[float, float]] = _p(
        "m", "circle centre; null = Eq (22)'s (-R, 0), so the circle starts at O", default=None)
    stop_time: typing.Optional[float] = _p(
        "s", "stop-and-hold: from this time the angular rate falls to 0 along a quintic "
        "smoothstep over stop_duration (C2: position, velocity, acceleration continuous), "
        "then the pose is held; null = never", 0.0, default=None)
    stop_duration: float = _p("s", "length of the stop's deceleration (stop_time)", 0.0,
                              lo_open=True, default=0.05)

    @property
    def centre_xy(self) -> tuple[float, float]:
        return self.centre if self.centre is not None else (-self.radius, 0.0)


@dataclass(frozen=True)
class ModelOptions:
    """Model choices. The paper's model: no damping, no axial term."""
    modes: int = _p("-", "assumed modes per link r (0 = rigid links)", 0, 6)
    damping_ratio: float = _p("-", "modal damping ratio zeta of every link mode", 0.0, 1.0,
                              default=0.0)
    axial_velocity_term: bool = _p(
        "-", "keep the -w*theta_dot axial velocity term that Eq (12) drops", default=False)


@dataclass(frozen=True)
class Load:
    """External load F_e on the platform at P (Eq 21): constant plus one harmonic term."""
    force: tuple[float, float] = _p("N", "constant force (F_x, F_y) at P, base frame",
                                    default=(0.0, 0.0))
    torque: float = _p("N m", "constant torque about P", default=0.0)
    harmonic_force: tuple[float, float] = _p("N", "amplitude of the harmonic force",
                                             default=(0.0, 0.0))
    harmonic_torque: float = _p("N m", "amplitude of the harmonic torque", default=0.0)
    harmonic_frequency: float = _p("Hz", "frequency of the harmonic term", 0.0, default=0.0)
    harmonic_phase: float = _p("rad", "phase of the harmonic term (sin)", default=0.0)


# Each integrator's default (rtol, atol), used where solver.rtol / solver.atol are unset:
# with them every manipulator keeps, at every 1 kHz sample of 2 s, the deviation within
# 2e-9 m, the actuator loads within 0.1 N / N m and the tip rates within 1e-3 m/s of an
# rtol = 1e-12 run (test/test_accuracy.py). The loads are the binding figure: they carry the
# undamped link modes (~830 Hz to ~2.6 kHz), whose phase over 2 s is set by the atol on the
# modal rates; the rigid entries are rtol-bound, so a separate atol per coordinate class
# buys nothing (measured). DOP853 at 5e-8 errs by <= 0.021 N (3-RPR; 0.039 N at 1e-7,
# 0.23 N at 1e-6) in 290k evaluations per 2 s; Radau needs more evaluations than that at any
# tolerance meeting the loads (507k at 1e-7, 0.042 N), plus its LU factorisations:
# benchmarks/bench_accuracy.py prints the curve, README and docs/model.md the figures.
METHOD_TOLERANCES = {"dop853": (1e-6, 5e-8), "radau": (1e-7, 1e-7)}


@dataclass(frozen=True)
class Solver:
    """Integrator (with constraint projection), its tolerances and the drift bound."""
    method: str = _p("-", "integrator: dop853 (explicit, order 8; the cheaper at the "
                     "default accuracy) or radau (Radau IIA, implicit, order 5; step set by "
                     "accuracy alone, the cheaper at loose tolerances)", default="dop853",
                     choices=tuple(METHOD_TOLERANCES))
    rtol: typing.Optional[float] = _p(
        "-", "relative tolerance; null = the method's default (METHOD_TOLERANCES)",
        1e-14, 1e-3, default=None)
    atol: typing.Optional[float] = _p(
        "m, rad", "absolute tolerance on coordinates and their rates (per s); null = the "
        "method's default", 0.0, lo_open=True, default=None)
    max_constraint_residual: float = _p("m", "closure residual that aborts the run",
                                        0.0, lo_open=True, default=1e-9)

    @property
    def tolerances(self) -> tuple[float, float]:
        """(rtol, atol) in effect: the ones set, else the method's defaults."""
        rtol, atol = METHOD_TOLERANCES[self.method]
        return (rtol if self.rtol is None else self.rtol,
                atol if self.atol is None else self.atol)


@dataclass(frozen=True)
class Study:
    """Evaluation window of the paper's study (max and time-averaged deviation)."""
    window: float = _p("s", "deviation window from t = 0", 0.0, lo_open=True, default=0.1)


@dataclass(frozen=True)
class Actuation:
    """Who moves the robot. prescribed (the paper): the driving constraints (Eqs 23-25) force
    rho_d, theta_d, phi_p along the reference and the efforts come out as multipliers.
    effort: those constraints are removed (the closure ones stay) and the effort u_q of each
    actuated joint q enters as a generalised force on its coordinate, Q_q += u_q: a force (N)
    along the cylinder axis for rho_i, a torque (N m) about the base joint A_i for theta_i,
    and for phi_p a torque (N m) on the platform about P from the ground frame (an ideal
    actuator, the effort counterpart of the paper's phi_p drive)."""
    mode: str = _p("-", "prescribed | effort", default="prescribed")
    joints: typing.Optional[tuple[str, ...]] = _p(
        "-", "actuated joints as named on /rpr/joint_states (rho_i, theta_i, phi_p); "
        "null = [rho_d, theta_d, phi_p] with d = driven_chain", default=None)
    limits: typing.Optional[tuple[float, ...]] = _p(
        "N (rho_i), N m (theta_i, phi_p)", "effort limit |u| per actuated joint (saturation); "
        "null = none", 0.0, lo_open=True, default=None)
    initial_state: str = _p(
        "-", "where a run starts: trajectory = on the reference at t = 0 with its rates (the "
        "paper's); rest = at the reference's start pose with zero rates (effort mode: a "
        "prescribed run starts on its drive, which moves from t = 0)",
        default="trajectory", choices=INITIAL_STATES)


@dataclass(frozen=True)
class Manipulator:
    """A whole n-RPR manipulator with its trajectory, options and solver settings."""
    name: str = _p("-", "display name")
    link: Link = _p("-", "flexible intermediate links (all alike)")
    cylinder: Cylinder = _p("-", "rigid cylinders A_iB_i (all alike)")
    platform: Platform = _p("-", "moving platform")
    chains: tuple[Chain, ...] = _p("-", "the RPR chains, n = len(chains)")
    driven_chain: int = _p("-", "1-based index of the chain whose rho and theta are driven", 1)
    trajectory: Trajectory = _p("-", "desired platform motion")
    model: ModelOptions = _p("-", "model options")
    load: Load = _p("-", "external platform load", default=Load())
    solver: Solver = _p("-", "solver settings", default=Solver())
    study: Study = _p("-", "study window", default=Study())
    actuation: Actuation = _p("-", "actuation mode and actuated joints", default=Actuation())

    @property
    def n(self) -> int:
        return len(self.chains)

    @property
    def r(self) -> int:
        return self.model.modes

    @property
    def actuated(self) -> tuple[str, ...]:
        """Names of the actuated joints (the default set when the file names none)."""
        d = self.driven_chain
        return self.actuation.joints or (f"rho_{d}", f"theta_{d}", "phi_p")

    @property
    def effort_mode(self) -> bool:
        return self.actuation.mode == "effort"

    def replace(self, **changes) -> "Manipulator":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain nested dict (YAML/JSON ready) of every parameter."""
        return _plain(dataclasses.asdict(self))


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


# ---------------------------------------------------------------- building and checking

def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _number(value, key: str) -> float:
    if isinstance(value, str):  # YAML 1.1 reads 70e9 (no exponent sign) as a string
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key}: expected a number, got {quote(value)}")
    if not math.isfinite(value):
        raise ParameterError(f"{key}: expected a finite number, got {quote(value)}")
    return float(value)


def _convert(tp, value, key: str):
    origin = typing.get_origin(tp)
    if origin is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return None if value is None else _convert(args[0], value, key)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ParameterError(f"{key}: expected a list, got {quote(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ParameterError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        return _number(value, key)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{key}: expected an integer, got {quote(value)}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"{key}: expected true or false, got {quote(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ParameterError(f"{key}: expected a string, got {quote(value)}")
        return value
    raise TypeError(f"unsupported parameter type {_type_name(tp)}")  # programming error


def _check_range(value, meta: dict, key: str) -> None:
    lo, hi, unit = meta.get("lo"), meta.get("hi"), meta.get("unit", "")
    unit = "" if unit == "-" else f" {unit}"
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        rel = ">" if meta.get("lo_open") else ">="
        raise ParameterError(f"{key} = {value}{unit} is out of range: must be {rel} {lo}{unit}")
    if hi is not None and value > hi:
        raise ParameterError(f"{key} = {value}{unit} is out of range: must be <= {hi}{unit}")


def _build(cls, data, prefix: str):
    if not isinstance(data, dict):
        raise ParameterError(f"{prefix or 'manipulator'}: expected a mapping, got {quote(data)}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else str(key)
            raise ParameterError(f"unknown key {quote(where)} "
                                 f"(known: {', '.join(sorted(names))})")
    kwargs = {}
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if f.name not in data:
            if f.default is dataclasses.MISSING:
                raise ParameterError(f"missing key '{key}'")
            continue
        value = _convert(hints[f.name], data[f.name], key)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            _check_range(value, f.metadata, key)
        elif isinstance(value, tuple) and f.metadata.get("lo") is not None:
            for i, v in enumerate(value):
                _check_range(v, f.metadata, f"{key}[{i}]")
        choices = f.metadata.get("choices")
        if choices and value not in choices:
            raise ParameterError(f"{key} = {value!r} is not one of: {', '.join(choices)}")
        kwargs[f.name] = value
    return cls(**kwargs)


# Derived quantities the model can represent. Each input may be in its own range and the
# combination still overflow, underflow or leave the integrator nothing to resolve (which
# ends in "KKT system became singular"); checked at load time, naming the inputs.
MAX_MODE_FREQUENCY = 1e6  # Hz: highest assumed bending mode of a link (explicit integrator)
MAX_MASS_RATIO = 1e9      # platform mass / link mass and back: the mass matrix stays solvable


def _check_physics(m: Manipulator) -> None:
    from .modes import alpha_root
    link = m.link
    inputs = (f"link.length = {link.length:g} m, link.diameter = {link.diameter:g} m, "
              f"link.density = {link.density:g} kg/m^3")
    mass, ei = link.mass, link.bending_stiffness
    if not (math.isfinite(mass) and mass > 0 and mass >= sys.float_info.min):
        raise ParameterError(f"link mass = {mass:g} kg is not representable (from {inputs})")
    if not (math.isfinite(ei) and ei >= sys.float_info.min):
        raise ParameterError(f"link bending stiffness EI = {ei:g} N m^2 is not representable "
                             f"(from link.youngs_modulus = {link.youngs_modulus:g} Pa, "
                             f"link.diameter = {link.diameter:g} m)")
    ratio = m.platform.mass / mass
    if not 1 / MAX_MASS_RATIO <= ratio <= MAX_MASS_RATIO:
        raise ParameterError(f"platform.mass = {m.platform.mass:g} kg is {ratio:.3g} times the "
                             f"link mass {mass:g} kg ({inputs}): outside 1/{MAX_MASS_RATIO:g}.."
                             f"{MAX_MASS_RATIO:g}, the mass matrix would be singular")
    top = alpha_root(m.r) ** 2 / (2 * math.pi) * math.sqrt(ei / link.mass_per_length) \
        / link.length ** 2
    if not top <= MAX_MODE_FREQUENCY:
        raise ParameterError(f"link bending mode {m.r} at {top:.3g} Hz exceeds the limit "
                             f"{MAX_MODE_FREQUENCY:g} Hz (from link.youngs_modulus = "
                             f"{link.youngs_modulus:g} Pa, {inputs})")


def _check_manipulator(m: Manipulator) -> Manipulator:
    if m.n < 1:
        raise ParameterError("chains: at least one chain is needed")
    if not 1 <= m.driven_chain <= m.n:
        raise ParameterError(f"driven_chain = {m.driven_chain} is out of range: must be 1..{m.n}")
    a = m.actuation
    if a.mode not in ACTUATION_MODES:
        raise ParameterError(f"actuation.mode = {a.mode!r}: must be one of "
                             f"{', '.join(ACTUATION_MODES)}")
    if a.joints is not None:
        joint_indices(m, a.joints, "actuation.joints")
        if not a.joints:
            raise ParameterError("actuation.joints: at least one joint is needed (or null)")
    if a.limits is not None and len(a.limits) != len(m.actuated):
        raise ParameterError(f"actuation.limits: expected {len(m.actuated)} values (one per "
                             f"actuated joint {', '.join(m.actuated)}), got {len(a.limits)}")
    _check_physics(m)
    return m


def joint_names(m: Manipulator) -> tuple[str, ...]:
    """Every joint as named on /rpr/joint_states, in coordinate order."""
    return (tuple(f"rho_{i}" for i in range(1, m.n + 1))
            + tuple(f"theta_{i}" for i in range(1, m.n + 1)) + ("phi_p",))


def joint_indices(m: Manipulator, names, what: str = "joints") -> tuple[int, ...]:
    """Coordinate indices in X of joints given by name (rho_i -> i-1, theta_i -> n+i-1,
    phi_p -> 2n+2); an unknown or repeated name is a ParameterError naming it."""
    known = joint_names(m)
    index = {name: (k if k < 2 * m.n else 2 * m.n + 2) for k, name in enumerate(known)}
    seen = set()
    for name in names:
        if name not in index:
            raise ParameterError(f"{what}: unknown joint {name!r} (known: {', '.join(known)})")
        if name in seen:
            raise ParameterError(f"{what}: joint {name!r} is named twice")
        seen.add(name)
    return tuple(index[name] for name in names)


def replace_trajectory(trajectory: Trajectory, **fields) -> Trajectory:
    """`trajectory` with `fields` replaced, each checked as in a manipulator file (type,
    finite, range): ParameterError naming the first bad one (a live change is such a value)."""
    unknown = set(fields) - {f.name for f in dataclasses.fields(Trajectory)}
    if unknown:
        raise ParameterError(f"unknown key 'trajectory.{sorted(unknown)[0]}'")
    return _build(Trajectory, {**_plain(dataclasses.asdict(trajectory)), **fields},
                  "trajectory")


def from_dict(data: dict) -> Manipulator:
    """Validated Manipulator from a nested dict (as read from YAML)."""
    return _check_manipulator(_build(Manipulator, data, ""))


# ---------------------------------------------------------------- files and overrides

def config_dir() -> Path:
    """msg_config/ beside the sources (checkout, editable install) or in the install share/."""
    here = Path(__file__).resolve().parents[2] / "msg_config"
    if here.is_dir():
        return here
    for prefix in [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]:
        candidate = Path(prefix) / "share" / "rpr_flex_ros" / "msg_config"
        if prefix and candidate.is_dir():
            return candidate
    raise ParameterError("msg_config directory not found (is rpr_flex_ros installed?)")


def _read_yaml(path: Path) -> dict:
    """The file's mapping; parsed once per (path, mtime, size), callers get a deep copy."""
    try:
        st = path.stat()
    except OSError as exc:
        raise ParameterError(f"cannot read manipulator file {path}: {exc.strerror}") from None
    return copy.deepcopy(_parse_yaml(str(path.resolve()), st.st_mtime_ns, st.st_size))


@functools.lru_cache(maxsize=64)
def _parse_yaml(path_text: str, mtime_ns: int, size: int) -> dict:
    data = inputs.load_yaml(path_text, "manipulator file")
    if not isinstance(data, dict):
        raise ParameterError(f"manipulator file {path_text}: expected a mapping at the top "
                             f"level, got {quote(data)}")
    return data


def parse_override(text: str) -> tuple[str, object]:
    """'link.diameter=0.006' -> ('link.diameter', 0.006); values are parsed as YAML."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ParameterError(f"override '{text}': expected KEY=VALUE, e.g. link.diameter=0.006")
    return key.strip(), inputs.parse_yaml(raw, f"override {quote(text)}")


def apply_overrides(data: dict, overrides: dict[str, object]) -> dict:
    """Set dotted keys in a nested dict; the key must exist (or be optional in the schema)."""
    data = copy.deepcopy(data)
    for dotted, value in overrides.items():
        if not isinstance(dotted, str):
            raise ParameterError(f"override key {quote(dotted)}: expected a dotted name, "
                                 f"e.g. link.diameter")
        parts = dotted.split(".")
        node, cls = data, Manipulator
        for depth, part in enumerate(parts):
            names = {f.name: f for f in dataclasses.fields(cls)} if cls else {}
            if part not in names:
                raise ParameterError(f"unknown key {quote(dotted)} in override")
            if depth == len(parts) - 1:
                node[part] = value
                break
            hint = typing.get_type_hints(cls)[part]
            if not dataclasses.is_dataclass(hint):
                raise ParameterError(f"unknown key {quote(dotted)} in override")
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                where = ".".join(parts[:depth + 1])
                raise ParameterError(f"override {quote(dotted)}: '{where}' is {quote(node)} "
                                     f"in the file, not a mapping of its keys")
            cls = hint
    return data


def load(manipulator: str | os.PathLike, overrides: dict[str, object] | None = None,
         modes: int | None = None) -> Manipulator:
    """Load a named manipulator (NAMED) or a YAML path, apply overrides, validate."""
    name = str(manipulator)
    path = config_dir() / "manipulators" / f"{name}.yaml" if name in NAMED else Path(name)
    if name not in NAMED and not path.exists():
        raise ParameterError(
            f"manipulator {quote(name)}: neither one of {', '.join(NAMED)} nor an "
            f"existing file")
    data = _read_yaml(path)
    overrides = dict(overrides or {})
    if modes is not None:
        overrides["model.modes"] = modes
    try:
        return from_dict(apply_overrides(data, overrides))
    except ParameterError as exc:
        if name in MANIPULATORS:
            raise
        raise ParameterError(f"manipulator file {path}: {exc}") from None
