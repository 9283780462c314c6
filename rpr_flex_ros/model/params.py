"""Typed, validated manipulator parameters (SI units), loaded from YAML with dotted overrides.

The defaults live in msg_config/manipulators/{1rpr,2rpr,3rpr}.yaml (reconstruction of the
paper's lost Table 1, see docs). Every field carries its unit and range in its metadata
(schema.field), so validation (schema.build), error messages and documentation come from one
place. This module holds the manipulator model, its checks across fields and its files.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import math
import os
import sys
import typing
from dataclasses import dataclass
from pathlib import Path

from .. import inputs, schema
from ..errors import ParameterError, quote
from ..schema import field
from .layout import Layout

MANIPULATORS = ("1rpr", "2rpr", "3rpr")  # the paper's study set (compare and demo iterate it)
NAMED = MANIPULATORS + ("3rpr_prismatic",)  # every name accepted wherever a manipulator is
ACTUATION_MODES = ("prescribed", "effort")
INITIAL_STATES = ("trajectory", "rest")

# The largest value of each kind of field: far beyond any planar manipulator, and far below
# what float64 can hold through the model's powers and products (a diameter to the 4th power
# in EI, a stop duration squared in the blend, frequencies squared in the accelerations).
MAX_LENGTH = 100.0          # m: lengths, positions, radii
MAX_MASS = 1e6              # kg
MAX_INERTIA = 1e6           # kg m^2
MAX_MODULUS = 1e13          # Pa (diamond: 1.2e12)
MAX_DENSITY = 1e5           # kg/m^3 (osmium: 2.26e4)
MAX_FORCE = 1e9             # N, and N m for torques
MAX_FREQUENCY = 1e4         # Hz: the trajectory's revolutions per second
MAX_LOAD_FREQUENCY = 1e6    # Hz: the harmonic load's
MAX_TIME = 1e6              # s: times and durations of a run
MIN_DURATION = 1e-6         # s: the shortest blend (its 1 / T^2 accelerations stay finite)
TURN = 2.0 * math.pi        # rad: angles and phases within one turn either way


@dataclass(frozen=True)
class Link:
    """Flexible intermediate link B_iC_i: a solid round Euler-Bernoulli rod (clamped-free)."""
    length: float = field("m", "link length l", 0.0, MAX_LENGTH, lo_open=True)
    diameter: float = field("m", "rod diameter d", 0.0, MAX_LENGTH, lo_open=True)
    youngs_modulus: float = field("Pa", "Young's modulus E", 0.0, MAX_MODULUS, lo_open=True)
    density: float = field("kg/m^3", "material density", 0.0, MAX_DENSITY, lo_open=True)

    @property
    def area(self) -> float:
        """Cross-section pi d^2 / 4, m^2."""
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
    inertia: float = field("kg m^2", "moment of inertia I_c about A_i", 0.0, MAX_INERTIA)


@dataclass(frozen=True)
class Platform:
    """Rigid moving platform C_1C_2C_3: equilateral, side b, centre P (end-effector)."""
    side: float = field("m", "side b; attachment radius r_PC = b/sqrt(3)", 0.0, MAX_LENGTH,
                        lo_open=True)
    mass: float = field("kg", "platform mass m_p", 0.0, MAX_MASS, lo_open=True)
    inertia: float = field("kg m^2", "moment of inertia I_p about P", 0.0, MAX_INERTIA,
                           lo_open=True)

    @property
    def attachment_radius(self) -> float:
        """r_PC = b / sqrt(3), m: distance from P to each attachment point C_i."""
        return self.side / math.sqrt(3.0)


@dataclass(frozen=True)
class Chain:
    """One RPR chain: base joint A_i and the angle phi_i of r_PC_i in the platform frame."""
    base_joint: tuple[float, float] = field("m", "position (X_Ai, Y_Ai) of the base joint A_i",
                                            -MAX_LENGTH, MAX_LENGTH)
    attachment_angle: float = field("rad", "angle phi_i of P->C_i in the platform frame",
                                    -TURN, TURN)


@dataclass(frozen=True)
class Trajectory:
    """Desired platform motion, Eq (22): a circle at constant orientation."""
    radius: float = field("m", "circle radius R", 0.0, MAX_LENGTH)
    frequency: float = field("Hz", "revolutions per second f (0 holds the start pose)", 0.0,
                             MAX_FREQUENCY)
    orientation: float = field("rad", "constant platform angle phi_p", -math.pi, math.pi)
    centre: typing.Optional[tuple[float, float]] = field(
        "m", "circle centre; null = Eq (22)'s (-R, 0), so the circle starts at O",
        -MAX_LENGTH, MAX_LENGTH, default=None)
    stop_time: typing.Optional[float] = field(
        "s", "stop-and-hold: from this time the angular rate falls to 0 along a quintic "
        "smoothstep over stop_duration (C2: position, velocity, acceleration continuous), "
        "then the pose is held; null = never", 0.0, MAX_TIME, default=None)
    stop_duration: float = field("s", "length of the stop's deceleration (stop_time)",
                                 MIN_DURATION, MAX_TIME, default=0.05)

    @property
    def centre_xy(self) -> tuple[float, float]:
        """The circle centre in effect: the one set, else Eq (22)'s (-R, 0)."""
        return self.centre if self.centre is not None else (-self.radius, 0.0)


@dataclass(frozen=True)
class ModelOptions:
    """Model choices. The paper's model: no damping, no axial term."""
    modes: int = field("-", "assumed modes per link r (0 = rigid links)", 0, 6)
    damping_ratio: float = field("-", "modal damping ratio zeta of every link mode", 0.0, 1.0,
                                 default=0.0)
    axial_velocity_term: bool = field(
        "-", "keep the -w*theta_dot axial velocity term that Eq (12) drops", default=False)


@dataclass(frozen=True)
class Load:
    """External load F_e on the platform at P (Eq 21): constant plus one harmonic term."""
    force: tuple[float, float] = field("N", "constant force (F_x, F_y) at P, base frame",
                                       -MAX_FORCE, MAX_FORCE, default=(0.0, 0.0))
    torque: float = field("N m", "constant torque about P", -MAX_FORCE, MAX_FORCE, default=0.0)
    harmonic_force: tuple[float, float] = field("N", "amplitude of the harmonic force",
                                                -MAX_FORCE, MAX_FORCE, default=(0.0, 0.0))
    harmonic_torque: float = field("N m", "amplitude of the harmonic torque", -MAX_FORCE,
                                   MAX_FORCE, default=0.0)
    harmonic_frequency: float = field("Hz", "frequency of the harmonic term", 0.0,
                                      MAX_LOAD_FREQUENCY, default=0.0)
    harmonic_phase: float = field("rad", "phase of the harmonic term (sin)", -TURN, TURN,
                                  default=0.0)


# The solver defaults, chosen by the error budget (rpr_flex_ros.accuracy: the integration
# error at every 1 kHz sample of 0.1 s and 2 s against an rtol = 1e-12 reference, bounded by
# a tenth of what r -> r + 1 link modes change, never tighter than 0.1 % of the peak). Per
# damping regime, each method's (rtol, atol) and the method itself are the cheapest in CPU
# time on the stepping 3-RPR (dt = 1 ms over 2 s) that hold that budget on every manipulator
# and on the closed loop (test/test_accuracy.py holds each method's defaults to it;
# `benchmarks/bench_accuracy.py --pick` prints the candidates with their CPU time and worst
# error / budget). Undamped, DOP853's step is set by the stability of the 2.6 kHz link modes
# and Radau must resolve them; with damping they decay, and Radau's steps, set by accuracy
# alone, grow past DOP853's stability bound. DOP853 damped: 1e-7 costs what 1e-6 does (the
# step is the stability bound's) where 1e-6 leaves the budget (1-RPR at damping 0.005).
DAMPED_FROM = 0.005     # -, model.damping_ratio from which the damped defaults apply
METHOD_TOLERANCES = {   # (rtol, atol) per regime: (undamped, damped); atol in m, rad (per s)
    "dop853": ((1e-6, 1e-6), (1e-7, 1e-7)),
    "radau": ((1e-6, 1e-6), (1e-5, 1e-5)),
    # one step per 1 kHz sample on the prescribed runs (2 % more on the 3-RPR); a coarser
    # output grid lets the step grow only to ~1.5 ms (100 Hz: 7e-7 m, 0.2 N over 2 s)
    "exprb": ((1e-3, 5e-5), (1e-3, 5e-5)),
}
DEFAULT_METHOD = ("dop853", "radau")  # solver.method auto per regime: (undamped, damped)
AUTO = "auto"


@dataclass(frozen=True)
class Solver:
    """Integrator (with constraint projection), its tolerances and the drift bound."""
    method: str = field("-", "integrator: auto (by the damping: dop853 below "
                        f"model.damping_ratio {DAMPED_FROM:g}, radau from it), dop853 "
                        "(explicit, order 8; step bound by the stiffest link mode) or radau "
                        "(Radau IIA, implicit, order 5; step set by accuracy alone) or exprb "
                        "(exponential Rosenbrock, order 4; the link modes integrated "
                        "exactly, about one step per 1 kHz sample)",
                        default=AUTO, choices=(AUTO, *METHOD_TOLERANCES))
    rtol: typing.Optional[float] = field(
        "-", "relative tolerance; null = the method's default for the damping "
        "(METHOD_TOLERANCES)", 1e-14, 1e-3, default=None)
    atol: typing.Optional[float] = field(
        "m, rad", "absolute tolerance on coordinates and their rates (per s); null = the "
        "method's default for the damping", 0.0, lo_open=True, default=None)
    max_constraint_residual: float = field("m", "closure residual that aborts the run",
                                           0.0, lo_open=True, default=1e-9)

    def settings(self, damping_ratio: float) -> tuple[str, float, float]:
        """(method, rtol, atol) in effect at model.damping_ratio: the ones set, else the
        defaults of the damping regime."""
        damped = int(damping_ratio >= DAMPED_FROM)
        method = DEFAULT_METHOD[damped] if self.method == AUTO else self.method
        rtol, atol = METHOD_TOLERANCES[method][damped]
        return (method, rtol if self.rtol is None else self.rtol,
                atol if self.atol is None else self.atol)


@dataclass(frozen=True)
class Study:
    """Evaluation window of the paper's study (max and time-averaged deviation)."""
    window: float = field("s", "deviation window from t = 0", 0.0, MAX_TIME, lo_open=True,
                          default=0.1)


@dataclass(frozen=True)
class Actuation:
    """Who moves the robot. prescribed (the paper): the driving constraints (Eqs 23-25) force
    rho_d, theta_d, phi_p along the reference and the efforts come out as multipliers.
    effort: those constraints are removed (the closure ones stay) and the effort u_q of each
    actuated joint q enters as a generalised force on its coordinate, Q_q += u_q: a force (N)
    along the cylinder axis for rho_i, a torque (N m) about the base joint A_i for theta_i,
    and for phi_p a torque (N m) on the platform about P from the ground frame (an ideal
    actuator, the effort counterpart of the paper's phi_p drive)."""
    mode: str = field("-", "prescribed | effort", default="prescribed", choices=ACTUATION_MODES)
    joints: typing.Optional[tuple[str, ...]] = field(
        "-", "actuated joints as named on /rpr/joint_states (rho_i, theta_i, phi_p); "
        "null = [rho_d, theta_d, phi_p] with d = driven_chain", default=None, nonempty=True)
    limits: typing.Optional[tuple[float, ...]] = field(
        "N (rho_i), N m (theta_i, phi_p)", "effort limit |u| per actuated joint (saturation); "
        "null = none", 0.0, MAX_FORCE, lo_open=True, default=None)
    initial_state: str = field(
        "-", "where a run starts: trajectory = on the reference at t = 0 with its rates (the "
        "paper's); rest = at the reference's start pose with zero rates (effort mode: a "
        "prescribed run starts on its drive, which moves from t = 0)",
        default="trajectory", choices=INITIAL_STATES)


@dataclass(frozen=True)
class Manipulator:
    """A whole n-RPR manipulator with its trajectory, options and solver settings."""
    name: str = field("-", "display name")
    link: Link = field("-", "flexible intermediate links (all alike)")
    cylinder: Cylinder = field("-", "rigid cylinders A_iB_i (all alike)")
    platform: Platform = field("-", "moving platform")
    chains: tuple[Chain, ...] = field("-", "the RPR chains, n = len(chains)")
    driven_chain: int = field("-", "1-based index of the chain whose rho and theta are driven", 1)
    trajectory: Trajectory = field("-", "desired platform motion")
    model: ModelOptions = field("-", "model options")
    load: Load = field("-", "external platform load", default=Load())
    solver: Solver = field("-", "solver settings", default=Solver())
    study: Study = field("-", "study window", default=Study())
    actuation: Actuation = field("-", "actuation mode and actuated joints", default=Actuation())

    @property
    def n(self) -> int:
        """Number of chains."""
        return len(self.chains)

    @property
    def r(self) -> int:
        """Assumed modes per link."""
        return self.model.modes

    @property
    def actuated(self) -> tuple[str, ...]:
        """Names of the actuated joints (the default set when the file names none)."""
        d = self.driven_chain
        return self.actuation.joints or (f"rho_{d}", f"theta_{d}", "phi_p")

    @property
    def actuated_coordinates(self) -> tuple[int, ...]:
        """Indices in X (layout.Layout) of the actuated joints, in the order of `actuated`."""
        return Layout(self.n, self.r).joint_indices(self.actuated, "actuation.joints")

    @property
    def effort_mode(self) -> bool:
        """Whether the actuated joints take efforts (actuation.mode = effort)."""
        return self.actuation.mode == "effort"

    def replace(self, **changes) -> "Manipulator":
        """A copy with the given parts replaced (not re-validated: for validated parts)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain nested dict (YAML/JSON ready) of every parameter."""
        return schema.plain(self)


# ---------------------------------------------------------------- checks across fields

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
    if a.joints is not None:
        Layout(m.n, m.r).joint_indices(a.joints, "actuation.joints")
    if a.limits is not None and len(a.limits) != len(m.actuated):
        raise ParameterError(f"actuation.limits: expected {len(m.actuated)} values (one per "
                             f"actuated joint {', '.join(m.actuated)}), got {len(a.limits)}")
    _check_physics(m)
    return m


def from_dict(data: dict) -> Manipulator:
    """Validated Manipulator from a nested dict (as read from YAML)."""
    return _check_manipulator(schema.build(Manipulator, data))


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


def load(manipulator: str | os.PathLike, overrides: dict[str, object] | None = None,
         modes: int | None = None) -> Manipulator:
    """Load a named manipulator (NAMED) or a YAML path, apply overrides, validate."""
    name = str(manipulator)
    path = config_dir() / "manipulators" / f"{name}.yaml" if name in NAMED else Path(name)
    if name not in NAMED and not os.path.exists(path):  # False for a name too long, too
        raise ParameterError(
            f"manipulator {quote(name)}: neither one of {', '.join(NAMED)} nor an "
            f"existing file")
    data = _read_yaml(path)
    overrides = dict(overrides or {})
    if modes is not None:
        overrides["model.modes"] = modes
    try:
        return from_dict(schema.apply_overrides(Manipulator, data, overrides))
    except ParameterError as exc:
        if name in MANIPULATORS:
            raise
        raise ParameterError(f"manipulator file {path}: {exc}") from None
