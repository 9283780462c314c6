"""ROS parameters of the nodes, declared in one place: type, default, unit, range, description.

Each node declares its list with `declare`, which turns rclpy's type and range rejections
into one ParameterError line naming the parameter, the value and the limit. Values are
read-only (a running simulation does not change its model) unless the spec is `live`.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from ..errors import ParameterError
from ..model import params
from ..model.kinematics import check_trajectory


@dataclass(frozen=True)
class Spec:
    """One parameter. default None declares a typed parameter without a value (array_type)."""
    name: str
    default: object
    unit: str
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    array_type: Parameter.Type | None = None
    live: bool = False  # may be set while the node runs (read when used)

    def descriptor(self) -> ParameterDescriptor:
        unit = "" if self.unit == "-" else f" [{self.unit}]"
        d = ParameterDescriptor(name=self.name, description=self.description + unit,
                                read_only=not self.live)
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        if isinstance(self.default, float) and self.lo is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo),
                                                         to_value=float(self.hi), step=0.0)]
        elif isinstance(self.default, int) and self.lo is not None:
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi),
                                            step=1)]
        return d

    def limits(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.lo is None:
            return self.description
        unit = "" if self.unit == "-" else f" {self.unit}"
        return f"{self.lo:g}..{self.hi:g}{unit}"


SHARED = (
    Spec("manipulator", "3rpr", "-",
         "1rpr | 2rpr | 3rpr (defaults of msg_config/manipulators) or a manipulator YAML path"),
    Spec("overrides", None, "-",
         "manipulator parameters as KEY=VALUE with dotted YAML keys, e.g. solver.rtol=1e-8",
         array_type=Parameter.Type.STRING_ARRAY),
    Spec("publish_rate", 1000.0, "Hz", "samples per second of simulation time; samples and "
         "preview points lie at t_k = k / publish_rate", 1.0, 100_000.0),
    Spec("wait_for_subscribers", 0, "-", "before t = 0, wait until the node's gate topic "
         "(simulator: /rpr/platform_pose, trajectory: /rpr/reference_pose) has this many "
         "subscribers, so that a recorder or a test misses no sample", 0, 1000),
    Spec("peer_timeout", 5.0, "s", "wall-clock time a peer of a running pipeline may stay "
         "silent before the node exits 2 naming the topic (simulator: /rpr/actuator_command "
         "once a trajectory node is there; trajectory: /clock while its publisher is still "
         "there); 0 = wait forever", 0.0, 3600.0),
)

SIMULATOR = SHARED + (
    Spec("modes", 0, "-", "assumed modes per link r; 0 = the manipulator file's value", 0, 6),
    Spec("real_time_factor", 1.0, "-",
         "simulation seconds per wall-clock second; 0 = as fast as possible", 0.0, 1000.0),
    Spec("duration", 0.0, "s", "publish the state at t = duration and exit 0; 0 = run until "
         "stopped", 0.0, 1.0e6),
    Spec("reference_source", "topic", "-", "drive from /rpr/actuator_command (topic) or from "
         "the manipulator file's built-in Eq 22 reference (internal)",
         choices=("topic", "internal")),
    Spec("start_paused", False, "-", "start paused at t = 0 (play, step or reset through "
         "the simulation services)"),
    Spec("step_count", 1, "-", "samples one call of ~/step advances (std_srvs services)",
         1, 1_000_000, live=True),
    Spec("marker_rate", 50.0, "Hz", "/rpr/markers per second of simulation time, on every "
         "round(publish_rate / marker_rate)-th sample; 0 = no markers", 0.0, 100_000.0),
    Spec("actuation", "prescribed", "-", "prescribed: the drive moves rho_d, theta_d, phi_p "
         "(the paper); effort: the actuated joints of the manipulator file take "
         "/rpr/effort_command (overrides the file's actuation.mode)",
         choices=params.ACTUATION_MODES),
    Spec("sync", "free", "-", "effort mode: free = paced by real_time_factor, the latest "
         "command held; lockstep = publish t_k, wait for the command stamped t_k, integrate "
         "[t_k, t_k+1] with it (independent of wall-clock speed)", choices=("free", "lockstep")),
    Spec("effort_timeout", 0.1, "s", "sync free: a command older than this (wall clock) "
         "drops the efforts to zero, with one warning", 1.0e-3, 1.0e3),
)

CONTROLLER = SHARED + (
    Spec("modes", 0, "-", "assumed modes per link r of the model the law reads (as the "
         "simulator's); 0 = the manipulator file's value", 0, 6),
    Spec("law", "pd", "-", "pd = PD on the actuated joints + rigid feedforward; tip = with "
         "the errors measured at the platform through the tip deflections",
         choices=("pd", "tip")),
    Spec("gains", None, "-", "controller gains as KEY=VALUE, e.g. kp_rho=2e4 "
         "(control.laws.Gains: names, units, ranges)", array_type=Parameter.Type.STRING_ARRAY),
)

TRAJECTORY = SHARED + (
    Spec("radius", 0.03, "m", "circle radius R (Eq 22)", 0.0, 1.0),
    Spec("frequency", 10.0, "Hz", "revolutions per second f (Eq 22)", 0.0, 1000.0),
    Spec("orientation", math.pi / 4, "rad", "constant platform angle phi_p (Eq 22)",
         -math.pi, math.pi),
    Spec("centre", None, "m", "circle centre [x, y]; unset = Eq 22's (-R, 0), the circle "
         "starts at the origin", array_type=Parameter.Type.DOUBLE_ARRAY),
    Spec("preview_horizon", 0.05, "s", "time span of each /rpr/actuator_command preview; "
         "a new one is sent every half horizon of simulation time", 1.0e-4, 10.0),
)


def declare(node, specs: tuple[Spec, ...]) -> dict[str, object]:
    """Declare every spec on node and return {name: value}; unset arrays read as None."""
    values = {}
    for spec in specs:
        default = spec.array_type if spec.default is None else spec.default
        try:
            value = node.declare_parameter(spec.name, default, spec.descriptor()).value
        except ParameterException as exc:
            raise ParameterError(f"parameter {spec.name} rejected ({exc}): must be "
                                 f"{_kind(spec)}, {spec.limits()}") from None
        if spec.choices and value not in spec.choices:
            raise ParameterError(f"parameter {spec.name} = {value!r} is not {spec.limits()}")
        values[spec.name] = value
    warn_unknown(node)
    return values


def warn_unknown(node) -> None:
    """One warning per parameter given to node (-p, --params-file) that neither it nor any
    node of the pipeline declares, naming the nearest declared one: a misspelt name would
    otherwise be ignored in silence. Names another pipeline node declares are quiet, as one
    parameter file serves them all (msg_config/pipeline.yaml)."""
    declared = set(node._parameters)  # rclpy keeps no public list of either
    known = declared | {s.name for s in SIMULATOR + TRAJECTORY}
    for name in sorted(node._parameter_overrides):
        if name in known or name.startswith("qos_overrides."):
            continue
        near = difflib.get_close_matches(name, sorted(declared), n=1, cutoff=0.6)
        node.get_logger().warning(
            f"unknown parameter {name!r} ignored: {node.get_name()} declares no such "
            + (f"parameter (did you mean {near[0]!r}?)" if near else
               f"parameter (it declares {', '.join(sorted(declared))})"))


def _kind(spec: Spec) -> str:
    if spec.array_type is not None:
        return "a list of " + spec.array_type.name.split("_")[0].lower()
    if isinstance(spec.default, list):  # a default list sets the type (recorder topics)
        return "a list of " + Parameter.Type.from_parameter_value(spec.default).name.split(
            "_")[0].lower()
    return {bool: "a bool", int: "an integer", float: "a double (write 5.0, not 5)",
            str: "a string"}[type(spec.default)]


def manipulator(values: dict[str, object], extra: dict[str, object] | None = None,
                modes: int | None = None) -> params.Manipulator:
    """The validated Manipulator named by the shared parameters, with overrides applied."""
    overrides = dict(params.parse_override(text) for text in values["overrides"] or ())
    overrides.update(extra or {})
    return params.load(values["manipulator"], overrides, modes)


def check_reachable(m: params.Manipulator) -> None:
    """WorkspaceError unless the Eq 22 circle stays in every chain's stroke; the circle is
    periodic, so one revolution (the start pose when f = 0) covers every later time."""
    f = m.trajectory.frequency
    check_trajectory(m, 1.0 / f if f > 0 else 0.0)
