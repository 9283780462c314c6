"""ROS parameters of the nodes, declared in one place: type, default, unit, range, description.

A parameter that sets a manipulator quantity (`key`, a dotted manipulator key) takes its
unit, range and description from the model's metadata (model/params.py) and its default
from the manipulator file, so the node, the YAML files and the docs share one range. The
others are defined here. Each node declares its list with `declare`, which turns rclpy's
type and range rejections into one ParameterError line naming the parameter, the value and
the limit. Parameters marked `live` change at run time through `on_set`; every other one
is refused with the reason it is fixed (`fixed`), not rclpy's bare "read-only" (which
cannot say why), so their descriptors are not read_only.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import textwrap
import typing
from dataclasses import dataclass, fields

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterException, ParameterNotDeclaredException
from rclpy.parameter import Parameter

from .. import schema
from ..control import UPDATE_TIMEOUT
from ..errors import ControllerError, ParameterError
from ..model import params
from ..model.trajectory import Plan
from . import claim
from .pacing import MAX_REAL_TIME_FACTOR

MODEL = "the simulated model is built from it at start"
LAW = "the control law is built from it at start"
GRID = "the sample times t_k = k / publish_rate are fixed for the run"


@dataclass(frozen=True)
class Spec:
    """One parameter. default None: typed by array_type without a value, or (with key)
    the manipulator file's value. live: may change at run time; fixed: why it may not.
    dynamic: any type is taken (a gain given as 20000 or "2e4" for a float), the caller
    converts and checks it (schema.build)."""
    name: str
    default: object
    unit: str
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    array_type: Parameter.Type | None = None
    key: str = ""
    live: bool = False
    fixed: str = MODEL
    dynamic: bool = False

    def descriptor(self, default=None) -> ParameterDescriptor:
        """The ROS descriptor: description with unit and live/fixed, range, choices."""
        unit = "" if self.unit == "-" else f" [{self.unit}]"
        when = " Live: may be set at run time." if self.live else f" Fixed: {self.fixed}."
        d = ParameterDescriptor(name=self.name, description=self.description + unit + when,
                                dynamic_typing=self.dynamic)
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        value = self.default if default is None else default
        if self.lo is None and self.hi is None:
            return d
        lo = -math.inf if self.lo is None else self.lo
        hi = math.inf if self.hi is None else self.hi
        if isinstance(value, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
        elif isinstance(value, int) and not isinstance(value, bool):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        return d

    def limits(self) -> str:
        """The allowed values in words, for error messages."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        unit = "" if self.unit == "-" else f" {self.unit}"
        if self.lo is not None and self.hi is not None:
            return f"{self.lo:g}..{self.hi:g}{unit}"
        if self.lo is not None:
            return f">= {self.lo:g}{unit}"
        if self.hi is not None:
            return f"<= {self.hi:g}{unit}"
        return self.description


def _model_field(key: str) -> tuple[dataclasses.Field, object]:
    """The dataclass field of a dotted manipulator key and its type."""
    return schema.lookup(params.Manipulator, key)


def model_spec(name: str, key: str, live: bool = False, fixed: str = MODEL,
               description: str = "") -> Spec:
    """A parameter for the manipulator quantity `key`: unit, range and description from the
    model's metadata, default from the manipulator file (at declare time)."""
    f, tp = _model_field(key)
    meta = f.metadata
    array = Parameter.Type.DOUBLE_ARRAY if typing.get_origin(tp) is typing.Union else None
    return Spec(name, None, meta["unit"], description or f"{meta['doc']} ({key})",
                meta["lo"], meta["hi"], array_type=array, key=key, live=live, fixed=fixed)


SHARED = (
    Spec("manipulator", "3rpr", "-",
         "1rpr | 2rpr | 3rpr (defaults of msg_config/manipulators) or a manipulator YAML path"),
    Spec("overrides", None, "-",
         "manipulator parameters as KEY=VALUE with dotted YAML keys, e.g. solver.rtol=1e-8; "
         "[] = none",
         array_type=Parameter.Type.STRING_ARRAY),
    Spec("publish_rate", 1000.0, "Hz", "samples per second of simulation time; samples and "
         "preview points lie at t_k = k / publish_rate", 1.0, 100_000.0, fixed=GRID),
    Spec("wait_for_subscribers", 0, "-", "before t = 0, wait until the node's gate topic "
         "(simulator: /rpr/platform_pose, trajectory: /rpr/reference_pose) has this many "
         "subscribers, so that a recorder or a test misses no sample", 0, 1000,
         fixed="it only gates the start"),
    Spec("peer_timeout", 5.0, "s", "wall-clock time a peer of a running pipeline may stay "
         "silent before the node exits 2 naming the topic (simulator: /rpr/actuator_command "
         "once a trajectory node is there, /rpr/effort_command in lockstep, for a controller "
         "and for each command; trajectory: /clock while its publisher is still there); "
         "0 = wait forever", 0.0, 3600.0,
         fixed="the peer watch is set at start"),
)

LAW_SPEC = Spec("law", "pd", "-", "the controller plugin: pd = PD on the actuated joints + "
                "rigid feedforward; tip = with the errors measured at the platform through "
                "the tip deflections; or another installed plugin's name (entry point group "
                "rpr_flex_ros.controllers) or module:Class. Its gains are the parameters "
                "gains.NAME", fixed=LAW)
# the gains as KEY=VALUE: the recorder's way to be told them for the bag's control record
GAINS_SPEC = Spec("gains", None, "-", "controller gains as KEY=VALUE, e.g. kp_rho=2e4 (the "
                  "controller plugin's Gains: names, units, ranges); [] = the law's defaults",
                  array_type=Parameter.Type.STRING_ARRAY, fixed=LAW)

UPDATE_TIMEOUT_SPEC = Spec(
    "update_timeout", UPDATE_TIMEOUT, "s", "wall-clock time one update of the controller "
    "plugin may take before the node exits 2 naming it (a watchdog outside the loop's "
    "thread); 0 = no watchdog", 0.0, 3600.0, fixed=LAW)

SYNC_SPEC = Spec("sync", "free", "-", "effort mode: free = paced by real_time_factor, the "
                 "latest command held; lockstep = publish t_k, wait for the command stamped "
                 "t_k, integrate [t_k, t_k+1] with it (independent of wall-clock speed)",
                 choices=("free", "lockstep"), fixed="the drive is chosen at start")

SIMULATOR = SHARED + (
    model_spec("modes", "model.modes"),
    Spec("real_time_factor", 1.0, "-",
         "simulation seconds per wall-clock second; 0 = as fast as possible", 0.0,
         MAX_REAL_TIME_FACTOR,
         live=True),
    Spec("duration", 0.0, "s", "publish the state at t = duration and exit 0; 0 = run until "
         "stopped", 0.0, 1.0e6, fixed="the run's end is set at start"),
    Spec("reference_source", "topic", "-", "drive from /rpr/actuator_command (topic) or from "
         "the manipulator file's built-in Eq 22 reference (internal)",
         choices=("topic", "internal"), fixed="the drive is chosen at start"),
    Spec("start_paused", False, "-", "start paused at t = 0 (play, step or reset through "
         "the simulation services)", fixed="it only sets the start"),
    Spec("step_count", 1, "-", "samples one call of ~/step advances (std_srvs services)",
         1, 1_000_000, live=True),
    Spec("marker_rate", 50.0, "Hz", "/rpr/markers per second of simulation time, on every "
         "round(publish_rate / marker_rate)-th sample; 0 = no markers", 0.0, 100_000.0,
         live=True),
    Spec("tf_rate", 50.0, "Hz", "/tf and /rpr/urdf_joint_states per second of simulation "
         "time, on every round(publish_rate / tf_rate)-th sample, stamped like the state; "
         "0 = none (/tf needs tf2_msgs: without it the URDF joint state goes out alone)",
         0.0, 100_000.0, live=True),
    Spec("deflection_exaggeration", 1.0, "-", "the link deflections drawn this many times "
         "larger in the segment frames of /tf, the URDF joint state and /rpr/markers (a "
         "100 um bend shows at 100); the tips, the platform and the state topics stay true",
         0.0, 1.0e4, live=True),
    Spec("actuation", "prescribed", "-", "prescribed: the drive moves rho_d, theta_d, phi_p "
         "(the paper); effort: the actuated joints of the manipulator file take "
         "/rpr/effort_command (overrides the file's actuation.mode; a controller "
         "implies effort)",
         choices=params.ACTUATION_MODES, fixed="the drive is chosen at start"),
    SYNC_SPEC,
    Spec("effort_timeout", 0.1, "s", "sync free: a command older than this (wall clock) "
         "drops the efforts to zero, with one warning", 1.0e-3, 1.0e3,
         fixed="the drive is chosen at start"),
    Spec("controller", "", "-", "a controller plugin run in this node's own loop (effort "
         "mode, whatever actuation says; sync and effort_timeout do not apply): pd, tip, an "
         "installed plugin's name (entry point group rpr_flex_ros.controllers) or "
         "module:Class, its efforts held over each sample (ZOH) and published on "
         "/rpr/effort_command; its gains are the parameters gains.NAME (live); '' = none "
         "(the efforts come from /rpr/effort_command)", fixed=LAW),
    UPDATE_TIMEOUT_SPEC,
)

CONTROLLER = SHARED + (
    model_spec("modes", "model.modes", description="assumed modes per link r of the model "
               "the law reads (model.modes, as the simulator's)"),
    LAW_SPEC,
    UPDATE_TIMEOUT_SPEC,
)


GAIN_TYPES = (float, int, bool, str)  # what a gain can be as a ROS parameter


def gain_specs(cls, live: bool = False) -> tuple[Spec, ...]:
    """The parameters gains.NAME of a controller plugin class, from its Gains' schema.field
    metadata (default, unit, range, description), dynamically typed as the plugin's Gains
    convert and check what is given (schema.build); live: they may change at run time (the
    simulator's in-process controller). ControllerError for a gain no ROS parameter holds."""
    out = []
    for f in fields(cls.Gains):
        if type(f.default) not in GAIN_TYPES:
            raise ControllerError(f"controller {cls.__name__}: gain {f.name} = {f.default!r} "
                                  "cannot be a ROS parameter (float, int, bool or str)")
        meta = f.metadata
        out.append(Spec(f"gains.{f.name}", f.default, meta.get("unit", "-"),
                        meta.get("doc", f.name), meta.get("lo"), meta.get("hi"), live=live,
                        fixed=LAW, dynamic=True))
    return tuple(out)


def gains_of(cls, values: dict[str, object]) -> dict[str, object]:
    """{gain name: value} of a plugin class's gains.NAME parameters in values."""
    return {f.name: values[f"gains.{f.name}"] for f in fields(cls.Gains)}


# the trajectory node's, and the range a controller holds a change list it follows to
BLEND_TIME = Spec("blend_time", 0.05, "s", "a live change of radius, frequency, orientation "
                  "or centre blends C2 (quintic smoothstep, integrated phase) over this time "
                  "of sim time, from the end of the preview already sent", 1.0e-3, 10.0,
                  live=True)

TRAJECTORY = SHARED + (
    model_spec("radius", "trajectory.radius", live=True),
    model_spec("frequency", "trajectory.frequency", live=True),
    model_spec("orientation", "trajectory.orientation", live=True),
    model_spec("centre", "trajectory.centre", live=True,
               description="circle centre [x, y]; [] = Eq 22's (-R, 0): the circle starts at "
                           "the origin, and follows R when R changes (trajectory.centre)"),
    BLEND_TIME,
    Spec("preview_horizon", 0.05, "s", "time span of each /rpr/actuator_command preview; "
         "a new one is sent every half horizon of simulation time", 1.0e-4, 10.0,
         fixed="the preview length is set at start"),
)


def declare(node, specs: tuple[Spec, ...], apply=None, then=None) -> dict[str, object]:
    """Declare every spec on node and return {name: value}; an empty array reads as None;
    then({name: value}) -> more specs that depend on those values (a plugin's gains),
    declared in turn.
    Specs with a key take their default from the manipulator named by the parameters
    declared before them (manipulator, overrides); where the node names none (the recorder)
    they are not declared, as nothing could give them a value. No parameter is left unset:
    an array without a value is set to an explicit empty one of its type, so that
    `ros2 param dump | get | list` and parameter GUIs read every one (rclpy's batched
    GetParameters answers nothing when one of them is unset). `ros2 param set` on the node
    then goes to apply({name: value}) for live specs, which returns None (accepted) or the
    reason it refuses; every other spec is refused naming why it is fixed, and a name the
    node does not declare naming the nearest one it does. Once its parameters are valid, the
    node refuses to start where another of its name runs (nodes/claim.py)."""
    values: dict[str, object] = {}
    _declare_each(node, specs, values)
    if then is not None:
        more = tuple(then(values))
        _declare_each(node, more, values)
        specs = specs + more
    claim.refuse_duplicate(node)  # valid parameters, and nothing published yet
    _serve_set(node, specs, apply)
    warn_unknown(node)
    return values


def _declare_each(node, specs: tuple[Spec, ...], values: dict[str, object]) -> None:
    """Declare specs in turn, adding {name: value} to values (declare's loop)."""
    base = None
    for spec in specs:
        default = spec.default
        if spec.key and not values.get("manipulator"):
            continue  # the recorder names no manipulator: nothing to default from
        if spec.key:
            base = base or manipulator(values)
            default = _file_value(base, spec.key)
        if default is None:
            default = spec.array_type
        try:
            value = node.declare_parameter(spec.name, default,
                                           spec.descriptor(_plain(default))).value
        except ParameterException as exc:
            raise ParameterError(f"parameter {spec.name} rejected ({exc}): must be "
                                 f"{_kind(spec, default)}, {spec.limits()}") from None
        if value is None:  # an array without a value: an empty one of its type
            node.set_parameters([Parameter(spec.name, spec.array_type, [])])
        if spec.choices and value not in spec.choices:
            raise ParameterError(f"parameter {spec.name} = {value!r} is not {spec.limits()}")
        values[spec.name] = (list(value) or None) if spec.array_type and value else value


def _file_value(m: params.Manipulator, key: str):
    value = m
    for part in key.split("."):
        value = getattr(value, part)
    return list(value) if isinstance(value, tuple) else value


def _plain(default):
    return None if isinstance(default, Parameter.Type) else default


def model_values(specs: tuple[Spec, ...], values: dict[str, object]) -> dict[str, object]:
    """{manipulator key: value} of the specs that set a manipulator quantity."""
    return {s.key: values[s.name] for s in specs if s.key}


class UnknownParameter(ParameterNotDeclaredException):
    """A set of a name the node does not declare: rclpy's parameter service answers with
    str() of it (its own says "Invalid access to undeclared parameter(s): []")."""

    def __init__(self, message: str) -> None:
        super().__init__([])
        self.message = message

    def __str__(self) -> str:
        return self.message


def _serve_set(node, specs: tuple[Spec, ...], apply) -> None:
    by_name = {s.name: s for s in specs}

    def check_names(changed):
        for p in changed:
            if not node.has_parameter(p.name):
                raise UnknownParameter(unknown(node, p.name, "refused"))
        return changed

    def callback(changed) -> SetParametersResult:
        live = {}
        for p in changed:
            spec = by_name.get(p.name)
            if spec is None:  # use_sim_time and other rclpy parameters
                continue
            if not (spec.live and apply):
                return SetParametersResult(successful=False, reason=(
                    f"{p.name} cannot change while {node.get_name()} runs: {spec.fixed}"))
            live[p.name] = list(p.value) if spec.array_type else p.value
        reason = apply(live) if live else None
        return SetParametersResult(successful=reason is None, reason=reason or "")

    node.add_pre_set_parameters_callback(check_names)
    node.add_on_set_parameters_callback(callback)


def unknown(node, name: str, what: str) -> str:
    """Why node takes no parameter `name` (what: ignored, refused), naming the nearest one it
    declares."""
    declared = sorted(node._parameters)  # rclpy keeps no public list of them
    near = difflib.get_close_matches(name, declared, n=1, cutoff=0.6)
    return (f"unknown parameter {name!r} {what}: {node.get_name()} declares no such parameter "
            + (f"(did you mean {near[0]!r}?)" if near else f"(it declares {', '.join(declared)})"))


def warn_unknown(node) -> None:
    """One warning per parameter given to node (-p, --params-file) that neither it nor any
    node of the pipeline declares, naming the nearest declared one: a misspelt name would
    otherwise be ignored in silence. Names another pipeline node declares are quiet, as one
    parameter file serves them all (msg_config/pipeline.yaml)."""
    known = set(node._parameters) | {s.name for s in SIMULATOR + TRAJECTORY}
    for name in sorted(node._parameter_overrides):
        if name in known or name.startswith("qos_overrides."):
            continue
        node.get_logger().warning(unknown(node, name, "ignored"))


def _kind(spec: Spec, default) -> str:
    if spec.array_type is not None:
        return "a list of " + spec.array_type.name.split("_")[0].lower()
    if isinstance(spec.default, list):  # a default list sets the type (recorder topics)
        return "a list of " + Parameter.Type.from_parameter_value(spec.default).name.split(
            "_")[0].lower()
    return {bool: "a bool", int: "an integer", float: "a double (write 5.0, not 5)",
            str: "a string", list: "a list"}[type(default)]


def help_text(program: str, summary: str, specs: tuple[Spec, ...]) -> str:
    """What `NODE --help` prints: usage and every parameter of specs with its type, default,
    range and whether it is live, from the specs (as `ros2 param describe` says them)."""
    named = next((s.default for s in specs if s.name == "manipulator"), "")
    lines = [f"usage: {program} [--ros-args [-p NAME:=VALUE]... [--params-file FILE]]", "",
             summary, "", "parameters (NAME (type) = default; range; live or fixed):"]
    for spec in specs:
        if spec.key and not named:
            default = f"the manipulator file's {spec.key} (not declared without a manipulator)"
        elif spec.key:
            value = _file_value(params.load(named), spec.key)
            default = (f"the manipulator file's {spec.key} ({named}: "
                       f"{value if value is not None else []!r})")
        else:
            default = repr(spec.default if spec.default is not None else [])
        kind = (spec.array_type.name.lower() if spec.array_type
                else {int: "integer", float: "double"}[_model_field(spec.key)[1]] if spec.key
                else Parameter.Type.from_parameter_value(spec.default).name.lower())
        limits = "" if spec.limits() == spec.description else f"; {spec.limits()}"
        when = "live" if spec.live else "fixed"
        lines.append(f"  {spec.name} ({kind}) = {default}{limits}; {when}")
        lines += textwrap.wrap(spec.description, 92, initial_indent="      ",
                               subsequent_indent="      ")
    return "\n".join(lines)


def manipulator(values: dict[str, object], extra: dict[str, object] | None = None,
                modes: int | None = None) -> params.Manipulator:
    """The validated Manipulator named by the shared parameters, with overrides applied,
    then extra ({dotted key: value}, e.g. model_values)."""
    overrides = dict(schema.parse_override(text) for text in values.get("overrides") or ())
    overrides.update(extra or {})
    return params.load(values["manipulator"], overrides, modes)


def check_reachable(m: params.Manipulator) -> None:
    """WorkspaceError unless the Eq 22 circle stays in every chain's stroke; the circle is
    periodic, so one revolution (the start pose when f = 0) covers every later time."""
    Plan(m).check_reachable()
