"""Conversion between model arrays (SI units) and the standard messages of the topic contract.

Sim time is carried as integer nanoseconds: sample k of rate f is at round(k * 1e9 / f) ns,
so stamps are exact multiples of the publish period whatever the float rounding of k / f.
"""
from __future__ import annotations

import array
import importlib
import json
import math
import re

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from ..errors import RprFlexError
from ..topics import BASE_FRAME

NS = 1_000_000_000
LINK_WIDTH = 0.004  # m, line width of the drawn links
LINK_COLOUR = ColorRGBA(r=0.15, g=0.45, b=0.9, a=1.0)
PLATFORM_COLOUR = ColorRGBA(r=0.9, g=0.4, b=0.1, a=0.8)
PATH_WIDTH = 0.001  # m, line width of the drawn paths
REFERENCE_PATH, PLATFORM_PATH = "reference_path", "platform_path"  # their marker namespaces
PATH_COLOURS = {REFERENCE_PATH: ColorRGBA(r=0.1, g=0.7, b=0.2, a=1.0),
                PLATFORM_PATH: ColorRGBA(r=0.9, g=0.4, b=0.1, a=1.0)}


def message_class(type_name: str):
    """'sensor_msgs/msg/JointState' -> the generated Python class."""
    pkg, kind, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        raise RprFlexError(f"message type {type_name} is not installed") from None


def message_type(topic):
    """The message class of a topics.Topic."""
    return message_class(topic.type)


def sample_ns(k: int, rate: float) -> int:
    """Sim time of sample k at rate (Hz), in ns."""
    return round(k * NS / rate)


def sample_index(t_ns: int, rate: float) -> int:
    """Index k of the sample at t_ns on the grid t_k = k / rate."""
    return round(t_ns * rate / NS)


def time_msg(t_ns: int) -> Time:
    """A builtin_interfaces/Time of t_ns."""
    stamp = Time()
    _stamp(stamp, t_ns)
    return stamp


def to_ns(stamp) -> int:
    """Time or Duration message -> ns."""
    return stamp.sec * NS + stamp.nanosec


def new(topic, names=(), frame: str = BASE_FRAME):
    """An empty message of a topics.Topic, in frame `frame` (the pipeline's base frame,
    model.frames.frame_prefix), joint names set: made once per topic and refilled by the
    set_* functions for every sample, because building a rosidl message costs about as much
    as publishing it (rclpy serialises at publish, so reuse is safe)."""
    msg = message_type(topic)()
    if hasattr(msg, "header"):
        msg.header.frame_id = frame
    if names:
        msg.name = list(names)
    return msg


def _stamp(stamp: Time, t_ns: int) -> None:
    stamp.sec, stamp.nanosec = t_ns // NS, t_ns % NS


def _doubles(values) -> array.array:
    """float64[] field value: an array('d') is taken as is by the generated setters."""
    return array.array("d", np.ascontiguousarray(values, float).tobytes())


def set_clock(msg: Clock, t_ns: int) -> Clock:
    """msg refilled for sim time t_ns."""
    _stamp(msg.clock, t_ns)
    return msg


def set_joint_state(msg: JointState, t_ns: int, position, velocity, effort=None) -> JointState:
    """msg refilled with the sample at t_ns (effort: where it is set)."""
    _stamp(msg.header.stamp, t_ns)
    msg.position, msg.velocity = _doubles(position), _doubles(velocity)
    if effort is not None:
        msg.effort = _doubles(effort)
    return msg


def set_effort(msg: JointState, t_ns: int, effort) -> JointState:
    """An effort command: the efforts (names already set) answering the sample at t_ns."""
    _stamp(msg.header.stamp, t_ns)
    msg.effort = _doubles(effort)
    return msg


def set_pose(msg: PoseStamped, t_ns: int, x: float, y: float, phi: float) -> PoseStamped:
    """Planar pose in the base frame: z = 0, yaw quaternion about z."""
    _stamp(msg.header.stamp, t_ns)
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(phi / 2), math.cos(phi / 2)
    return msg


def yaw(msg: PoseStamped) -> float:
    """phi_p (rad) of a planar pose: the yaw of its quaternion."""
    q = msg.pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


def markers(frame: str, links: np.ndarray, corners: np.ndarray,
            paths: dict[str, np.ndarray] | None = None) -> MarkerArray:
    """Deformed links (n, samples, 2) as line strips (ns 'links', id i), the platform
    corners (3, 2) as one filled triangle (ns 'platform') and each of paths {ns: points
    (K, 2)} as a thin line strip (the reference's and the platform's recent path), in
    frame `frame` (m); stamped 0: made once and refilled by set_markers (its Points cost far
    more to build than to refill)."""
    out = MarkerArray()
    for i, polyline in enumerate(links):
        out.markers.append(_marker(frame, "links", i, Marker.LINE_STRIP, polyline,
                                   LINK_COLOUR, LINK_WIDTH))
    out.markers.append(_marker(frame, "platform", 0, Marker.TRIANGLE_LIST, corners,
                               PLATFORM_COLOUR, 1.0))
    for ns, points in (paths or {}).items():
        out.markers.append(_marker(frame, ns, 0, Marker.LINE_STRIP, points, PATH_COLOURS[ns],
                                   PATH_WIDTH))
    return out


def set_markers(msg: MarkerArray, t_ns: int, links: np.ndarray, corners: np.ndarray,
                paths: dict[str, np.ndarray] | None = None) -> MarkerArray:
    """A markers() array refilled with the sample at t_ns (same shapes, paths in the same
    order)."""
    for marker, points in zip(msg.markers, (*links, corners, *(paths or {}).values())):
        _stamp(marker.header.stamp, t_ns)
        for point, (x, y) in zip(marker.points, points.tolist()):
            point.x, point.y = x, y
    return msg


def _marker(frame, ns, ident, kind, points, colour, width) -> Marker:
    m = Marker(ns=ns, id=ident, type=kind, action=Marker.ADD, color=colour)
    m.header.frame_id = frame
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = width
    m.points = [Point(x=float(x), y=float(y)) for x, y in points]
    return m


def pipeline_frame(name: str, kinematics: str, trajectory: str, source: str) -> str:
    """The preview's header.frame_id: 'NAME kinematics=K trajectory=T source=S', with the
    digests of preview.identity and S unique to the trajectory node that sent it."""
    return f"{name} kinematics={kinematics} trajectory={trajectory} source={source}"


def pipeline_identity(frame_id: str) -> tuple[str | None, str | None]:
    """(kinematics, source) of a preview's frame_id; None where it does not say."""
    fields = dict(f.split("=", 1) for f in frame_id.split() if "=" in f)
    return fields.get("kinematics"), fields.get("source")


def command_samples(msg: JointTrajectory):
    """(times ns (N,), pos, vel, acc (N, 3)) of a preview, absolute sim time."""
    t0 = to_ns(msg.header.stamp)
    times = np.array([t0 + to_ns(p.time_from_start) for p in msg.points], np.int64)
    arrays = [np.array([getattr(p, f) for p in msg.points], float).reshape(len(times), -1)
              for f in ("positions", "velocities", "accelerations")]
    return (times, *arrays)


MAX_CHANGES = 1000  # in one /rpr/trajectory_changes message: a plan evaluates each in turn
MAX_CHANGES_TEXT = 1000 * MAX_CHANGES  # characters: a change is written in about 200
MAX_JSON_DEPTH = 8  # nesting of a change list: {changes: [{centre_m: [x, y]}]} is 4 deep
MAX_NUMBER_DIGITS = 40  # characters of one number: a double needs at most 24 (-1.2345e-308)
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def _depth(text: str) -> int:
    """The deepest nesting of [ and { in JSON text, outside its strings (C-speed scans)."""
    bare = _JSON_STRING.sub("", text)
    opens = np.frombuffer(bare.encode(), np.uint8)
    steps = np.isin(opens, (ord("["), ord("{"))).astype(np.int64) \
        - np.isin(opens, (ord("]"), ord("}")))
    return int(np.cumsum(steps).max(initial=0))


def _json_number(text: str) -> float:
    """A JSON number of at most MAX_NUMBER_DIGITS characters, as a float (a 400-digit
    integer would overflow float conversion later, a million digits cost seconds)."""
    if len(text) > MAX_NUMBER_DIGITS:
        raise ValueError(f"a number of {len(text)} characters, more than {MAX_NUMBER_DIGITS}")
    return float(text)


def bounded_json(text: str):
    """json.loads within bounds: nesting at most MAX_JSON_DEPTH (checked before decoding:
    the decoder recurses once per level), numbers of at most MAX_NUMBER_DIGITS characters,
    read as floats (NaN and Infinity too: the caller names the key that holds one);
    ValueError naming the bound otherwise. The size is the caller's to bound."""
    depth = _depth(text)
    if depth > MAX_JSON_DEPTH:
        raise ValueError(f"nested {depth} deep, more than {MAX_JSON_DEPTH}")
    return json.loads(text, parse_int=_json_number, parse_float=_json_number)


def trajectory_changes(trajectory: str, changes) -> String:
    """/rpr/trajectory_changes: the accepted live changes (model.trajectory.Change, in order)
    of the plan that starts on the circle of digest `trajectory` (preview.identity)."""
    return String(data=json.dumps({"trajectory": trajectory, "changes": [
        {"start_s": c.start, "blend_time_s": c.blend_time, "radius_m": c.new.radius,
         "frequency_hz": c.new.frequency, "orientation_rad": c.new.orientation,
         "centre_m": None if c.new.centre is None else list(c.new.centre)}
        for c in changes]}))


def read_trajectory_changes(msg: String) -> tuple[str, list[tuple[float, float, dict]]]:
    """(trajectory digest, [(start, blend_time, fields of Plan.changed)]) of a
    /rpr/trajectory_changes message, decoded within bounds (MAX_CHANGES_TEXT characters,
    bounded_json, MAX_CHANGES changes); ValueError naming what is wrong with one."""
    def finite(value, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise ValueError(f"{key} = {value!r} is not a finite number")
        return float(value)

    def number(change, key: str) -> float:
        return finite(change[key], key)
    if len(msg.data) > MAX_CHANGES_TEXT:
        raise ValueError(f"not a trajectory change list: {len(msg.data)} characters, more "
                         f"than {MAX_CHANGES_TEXT}")
    try:
        data = bounded_json(msg.data)
        if len(data["changes"]) > MAX_CHANGES:
            raise ValueError(f"{len(data['changes'])} changes, more than {MAX_CHANGES}")
        rows = []
        for change in data["changes"]:
            centre = change["centre_m"]
            if centre is not None:
                if not isinstance(centre, list) or len(centre) != 2:
                    raise ValueError(f"centre_m = {centre!r} is not [x, y]")
                centre = tuple(finite(v, "centre_m") for v in centre)
            rows.append((number(change, "start_s"), number(change, "blend_time_s"),
                         {"radius": number(change, "radius_m"),
                          "frequency": number(change, "frequency_hz"),
                          "orientation": number(change, "orientation_rad"),
                          "centre": centre}))
        if not isinstance(data["trajectory"], str):
            raise ValueError(f"trajectory = {data['trajectory']!r} is not a digest")
        return data["trajectory"], rows
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"not a trajectory change list ({type(exc).__name__}: {exc})") \
            from None
