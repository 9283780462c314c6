"""The per-sample state messages as CDR bytes, written in place: what the nodes publish.

rclpy's Publisher.publish takes pre-serialised bytes (publish_raw): ~3 us of its own, where
a message object costs 10-13 us more to convert and serialise, five times per sample. The
messages of a run keep one layout (frame, joint names, array lengths), so each is laid out
once as CDR (little endian, as rmw_fastrtps writes it) and only its stamp and numbers are
rewritten per sample; padding is zero (rclpy leaves it unset). The bytes are those rclpy's
publish puts on the wire (same length; decoded, the message messages.set_* fills, field
for field: test_cdr.py). No rclpy here.
"""
from __future__ import annotations

import math
import struct

import numpy as np

from ..topics import BASE_FRAME

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little endian; offsets align from its end
NS = 1_000_000_000
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec


class _Layout:
    """A message's bytes written field by field in CDR order; each writer returns the
    offset of what it wrote, where the per-sample values go."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def _align(self, size: int) -> int:
        self.buf += bytes(-(len(self.buf) - len(ENCAPSULATION)) % size)
        return len(self.buf)

    def uint32(self, value: int = 0) -> int:
        at = self._align(4)
        self.buf += struct.pack("<I", value)
        return at

    def stamp(self) -> int:
        at = self._align(4)
        self.buf += bytes(_STAMP.size)
        return at

    def string(self, text: str) -> None:
        data = text.encode() + b"\0"
        self.uint32(len(data))
        self.buf += data

    def header(self, frame: str) -> int:
        """std_msgs/Header: its stamp's offset."""
        at = self.stamp()
        self.string(frame)
        return at

    def float64(self) -> int:
        at = self._align(8)
        self.buf += bytes(8)
        return at

    def float64s(self, count: int) -> int:
        """A float64[] of count elements (an empty one unaligned, as on the wire)."""
        self.uint32(count)
        at = self._align(8) if count else len(self.buf)
        self.buf += bytes(8 * count)
        return at


class _Message:
    """The bytes of one message and writable float64 views into them."""

    def __init__(self, layout: _Layout, stamp: int) -> None:
        self._buf, self._stamp = layout.buf, stamp

    def _doubles(self, at: int, count: int) -> np.ndarray:
        return np.frombuffer(self._buf, "<f8", count, at)

    def _set_stamp(self, t_ns: int) -> None:
        _STAMP.pack_into(self._buf, self._stamp, t_ns // NS, t_ns % NS)


class Clock(_Message):
    """rosgraph_msgs/Clock."""

    def __init__(self) -> None:
        layout = _Layout()
        super().__init__(layout, layout.stamp())

    def encode(self, t_ns: int) -> bytes:
        """The clock at t_ns."""
        self._set_stamp(t_ns)
        return bytes(self._buf)


# the arrays a JointState carries (the others empty): the joint states; tip deflections and
# modal states (no efforts); an effort command (efforts only)
STATE = ("position", "velocity", "effort")
MOTION = ("position", "velocity")
EFFORTS = ("effort",)


class JointState(_Message):
    """sensor_msgs/JointState of fixed joint names in `frame` (the pipeline's base frame),
    carrying the arrays named in `carried` (a subset of STATE, in its order; the others
    empty)."""

    def __init__(self, names, carried: tuple[str, ...], frame: str = BASE_FRAME) -> None:
        if tuple(a for a in STATE if a in carried) != tuple(carried) or not carried:
            raise ValueError(f"carried: a subset of {STATE} in that order, got {carried}")
        layout = _Layout()
        stamp = layout.header(frame)
        layout.uint32(len(names))
        for name in names:
            layout.string(name)
        n = len(names)
        at = {a: layout.float64s(n if a in carried else 0) for a in STATE}
        super().__init__(layout, stamp)
        self._arrays = [self._doubles(at[a], n) for a in carried]

    def encode(self, t_ns: int, *arrays) -> bytes:
        """The carried arrays of the joints (in STATE order), each in name order."""
        self._set_stamp(t_ns)
        for view, values in zip(self._arrays, arrays, strict=True):
            view[:] = values
        return bytes(self._buf)


class PoseStamped(_Message):
    """geometry_msgs/PoseStamped of a planar pose in `frame` (the pipeline's base frame): z =
    0, yaw quaternion about z (as messages.set_pose)."""

    def __init__(self, frame: str = BASE_FRAME) -> None:
        layout = _Layout()
        stamp = layout.header(frame)
        x = layout.float64()
        for _ in range(4):  # y, z, orientation x, y: float64s follow each other unpadded
            layout.float64()
        qz = layout.float64()
        layout.float64()  # w
        super().__init__(layout, stamp)
        self._xy, self._zw = self._doubles(x, 2), self._doubles(qz, 2)

    def encode(self, t_ns: int, x: float, y: float, phi: float) -> bytes:
        """The pose x, y (m), phi (rad) at t_ns."""
        self._set_stamp(t_ns)
        self._xy[0], self._xy[1] = float(x), float(y)
        self._zw[0], self._zw[1] = math.sin(phi / 2), math.cos(phi / 2)
        return bytes(self._buf)


class JointTrajectory(_Message):
    """trajectory_msgs/JointTrajectory of a fixed count of points of the named joints, each
    with positions, velocities and accelerations (efforts empty), frame_id fixed (a preview
    of the trajectory node: its pipeline's identity)."""

    def __init__(self, names, frame_id: str, points: int) -> None:
        layout = _Layout()
        stamp = layout.header(frame_id)
        layout.uint32(len(names))
        for name in names:
            layout.string(name)
        layout.uint32(points)
        n, arrays, durations = len(names), [], []
        for _ in range(points):
            arrays.append([layout.float64s(n) for _ in range(3)])
            layout.float64s(0)  # effort
            durations.append(layout.stamp())  # time_from_start: int32 sec, uint32 nanosec
        super().__init__(layout, stamp)
        start = len(ENCAPSULATION)  # float64s are 8-aligned from here
        self._values = np.frombuffer(self._buf, "<f8", (len(self._buf) - start) // 8, start)
        self._index = (np.array(arrays, np.int64) - start)[:, :, None] // 8 + np.arange(n)
        self._words = np.frombuffer(self._buf, "<u4")  # 4-aligned from the buffer's start
        self._seconds = np.array(durations, np.int64) // 4

    def encode(self, t0_ns: int, offsets_ns, pos, vel, acc) -> bytes:
        """The points at t0 + offset (ns), pos, vel, acc (points, joints)."""
        self._set_stamp(t0_ns)
        self._values[self._index] = np.stack([pos, vel, acc], axis=1)
        offsets = np.asarray(offsets_ns, np.int64)
        self._words[self._seconds], self._words[self._seconds + 1] = offsets // NS, offsets % NS
        return bytes(self._buf)
