"""Fixed-layout CDR for the per-step messages (joint_states, axis_effort, tool_reference, tool_state).

Per step and axis the graph exchanges one sensor_msgs/JointState each way; building and parsing
them as rclpy message objects costs more than the controller step itself. Their layout never
changes within a run (same names, same array sizes), so a template serialized once by rclpy
gives the byte offsets of the stamp and of each float64 array; a message is then written with
``struct.pack_into`` into a copy of the template and published as bytes (rclpy publishes
serialized data as is), and read with ``struct.unpack_from`` from a raw subscription. Anything
that does not match the template (another sender's layout, big-endian CDR) is deserialized the
ordinary way, so the wire format stays plain sensor_msgs/JointState for every other node.
"""
from __future__ import annotations

import struct

import numpy as np

from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

_STAMP = struct.Struct("<iI")
_SEC_MARK, _NSEC_MARK = 0x5EC0ABCD, 0x7A0BCDEF


def _marker(array: int, i: int) -> float:
    # distinct, exactly representable doubles whose bytes do not occur elsewhere in the template
    return struct.unpack("<d", struct.pack("<II", 0x9E3779B9 ^ (i * 2654435761 & 0xFFFFFFFF), 0x7FE12300 + array))[0]


class JointStateLayout:
    """CDR offsets of a JointState with fixed ``names`` and ``sizes`` = (position, velocity, effort) lengths."""

    def __init__(self, names, sizes=(None, None, None)):
        self.names = list(names)
        n = len(self.names)
        self.sizes = tuple(n if s is None else int(s) for s in sizes)
        msg = JointState(name=self.names)
        msg.header.stamp.sec, msg.header.stamp.nanosec = _SEC_MARK, _NSEC_MARK
        msg.position, msg.velocity, msg.effort = ([_marker(a, i) for i in range(size)]
                                                  for a, size in enumerate(self.sizes))
        raw = serialize_message(msg)
        if raw[:2] != b"\x00\x01":
            raise RuntimeError("rclpy did not serialize little-endian CDR")
        self.stamp_offset = raw.index(_STAMP.pack(_SEC_MARK, _NSEC_MARK))
        self.offsets = tuple(raw.index(struct.pack("<d", _marker(a, 0))) if size else None
                             for a, size in enumerate(self.sizes))
        self.formats = tuple(struct.Struct(f"<{size}d") for size in self.sizes)
        if not self.sizes[2]:
            raise ValueError("a JointState layout needs a non-empty effort array (it ends the message)")
        # serialize_message can hand back a buffer longer than the CDR (trailing bytes of its
        # allocation); the message ends with the last effort value
        self.template = raw[:self.offsets[2] + 8 * self.sizes[2]]
        # the names as CDR strings (length, bytes, NUL); the padding between fields is not
        # initialized by the serializer, so only these regions identify a layout
        self.name_regions = []
        at = self.stamp_offset + 8
        for name in self.names:
            encoded = struct.pack("<I", len(name.encode()) + 1) + name.encode() + b"\x00"
            at = raw.index(encoded, at)
            self.name_regions.append((at, encoded))
            at += len(encoded)

    def encode(self, sec: int, nanosec: int, position=(), velocity=(), effort=()) -> bytes:
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, self.stamp_offset, sec, nanosec)
        for values, offset, fmt in zip((position, velocity, effort), self.offsets, self.formats):
            if offset is not None:
                fmt.pack_into(buf, offset, *values)
        return bytes(buf)

    def matches(self, raw: bytes) -> bool:
        if len(raw) != len(self.template) or raw[1] != 1:        # same size, little-endian CDR
            return False
        return all(raw[o:o + len(e)] == e for o, e in self.name_regions)

    def stamp(self, raw: bytes) -> tuple[int, int]:
        return _STAMP.unpack_from(raw, self.stamp_offset)

    def values(self, raw: bytes, array: int) -> tuple:
        """(position, velocity, effort)[array] of a matching message."""
        return self.formats[array].unpack_from(raw, self.offsets[array])


class EffortLayouts:
    """The one-axis JointStates of ``axis_effort`` (name = [axis], effort = [u]) of several
    axes: ``lookup(raw)`` -> (axis, layout), or None for any other message, found by the name
    bytes in one dict look-up instead of trying each axis' layout."""

    def __init__(self, axes):
        self.layouts = {a: JointStateLayout([a], (0, 0, 1)) for a in axes}
        self._tables: dict[tuple[int, int, int], dict[bytes, tuple]] = {}
        for axis, layout in self.layouts.items():
            (at, encoded), = layout.name_regions
            self._tables.setdefault((len(layout.template), at, len(encoded)), {})[encoded] = (axis, layout)

    def lookup(self, raw: bytes):
        if raw[1] != 1:
            return None
        size = len(raw)
        for (length, at, n), table in self._tables.items():
            if size == length:
                hit = table.get(raw[at:at + n])
                if hit is not None:
                    return hit
        return None


def decode(raw: bytes, msg_type=JointState):
    """The ordinary path for a message that does not match a layout."""
    return deserialize_message(raw, msg_type)


class PoseStampedLayout:
    """CDR offsets of a geometry_msgs/PoseStamped with a fixed frame_id: the stamp and the seven
    doubles position (x, y, z), orientation (x, y, z, w), which CDR stores contiguously."""

    _POSE = struct.Struct("<7d")

    def __init__(self, frame_id: str = ""):
        from geometry_msgs.msg import PoseStamped

        self.frame_id = frame_id
        msg = PoseStamped()
        msg.header.frame_id = frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = _SEC_MARK, _NSEC_MARK
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z, o.x, o.y, o.z, o.w = (_marker(0, i) for i in range(7))
        raw = serialize_message(msg)
        if raw[:2] != b"\x00\x01":
            raise RuntimeError("rclpy did not serialize little-endian CDR")
        self.stamp_offset = raw.index(_STAMP.pack(_SEC_MARK, _NSEC_MARK))
        self.pose_offset = raw.index(struct.pack("<d", _marker(0, 0)))
        self.template = raw[:self.pose_offset + 56]
        encoded = frame_id.encode()
        self._frame = (self.stamp_offset + 8, struct.pack("<I", len(encoded) + 1) + encoded + b"\x00")

    def encode(self, sec: int, nanosec: int, pose) -> bytes:
        """``pose`` = (px, py, pz, qx, qy, qz, qw)."""
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, self.stamp_offset, sec, nanosec)
        self._POSE.pack_into(buf, self.pose_offset, *pose)
        return bytes(buf)

    def matches(self, raw: bytes) -> bool:
        at, frame = self._frame
        return len(raw) == len(self.template) and raw[1] == 1 and raw[at:at + len(frame)] == frame

    def stamp(self, raw: bytes) -> tuple[int, int]:
        return _STAMP.unpack_from(raw, self.stamp_offset)

    def pose(self, raw: bytes) -> tuple:
        return self._POSE.unpack_from(raw, self.pose_offset)


class JointTrajectoryLayout:
    """CDR of a trajectory_msgs/JointTrajectory block of the lockstep: fixed ``names`` (m axes),
    ``n`` points, point i with positions, velocities and accelerations of m values, no effort,
    time_from_start = i ``ts_ns``; header.frame_id ``frame_id``.

    The byte layout is computed from the CDR rules (4-byte lengths and 8-byte aligned doubles,
    relative to the payload after the 4-byte encapsulation header) and checked against rclpy's
    serializer once per layout. ``encode`` writes the (n, m) arrays of a block with one numpy
    assignment; ``decode`` reads them back from any message with the same layout, which
    ``matches`` tells from every length field, name and time_from_start (not the padding,
    which serializers leave uninitialized).
    """

    def __init__(self, names, n: int, ts_ns: int, frame_id: str = ""):
        self.names, self.n, self.ts_ns, self.frame_id = list(names), int(n), int(ts_ns), frame_id
        m = len(self.names)
        buf = bytearray(b"\x00\x01\x00\x00")
        fixed: list[tuple[int, int]] = []               # (offset, length) of the bytes that identify it
        doubles: list[int] = []                         # offset of each float64, in (array, point, axis) order

        def align(k: int) -> None:
            buf.extend(b"\x00" * (-(len(buf) - 4) % k))

        def uint32(value: int, fix: bool = True) -> None:
            align(4)
            if fix:
                fixed.append((len(buf), 4))
            buf.extend(struct.pack("<I", value))

        def string(text: str) -> None:
            encoded = text.encode() + b"\x00"
            uint32(len(encoded))
            fixed.append((len(buf), len(encoded)))
            buf.extend(encoded)

        align(4)
        self.stamp_offset = len(buf)
        buf.extend(b"\x00" * 8)
        string(frame_id)
        uint32(m)
        for name in self.names:
            string(name)
        uint32(self.n)
        offsets = [[[] for _ in range(self.n)] for _ in range(3)]
        for i in range(self.n):
            for array in range(3):
                uint32(m)
                align(8)
                offsets[array][i] = [len(buf) + 8 * j for j in range(m)]
                buf.extend(b"\x00" * (8 * m))
            uint32(0)                                   # effort
            align(4)
            fixed.append((len(buf), 8))
            buf.extend(_STAMP.pack(*divmod(i * self.ts_ns, 1_000_000_000)))
        doubles = np.array(offsets, dtype=np.int64).reshape(3, self.n, m)
        if np.any((doubles - 4) % 8):
            raise RuntimeError("JointTrajectory doubles off their 8-byte alignment")
        self.template = bytes(buf)
        self._index = (doubles - 4) // 8                  # into a float64 view of the payload
        self._fixed = np.concatenate([np.arange(o, o + k) for o, k in fixed])
        self._fixed_bytes = np.frombuffer(self.template, dtype=np.uint8)[self._fixed]
        self._check_against_rclpy()

    def _view(self, buf) -> np.ndarray:
        return np.frombuffer(buf, dtype="<f8", offset=4, count=(len(self.template) - 4) // 8)

    def encode(self, sec: int, nanosec: int, position, velocity, acceleration) -> bytes:
        """The block's CDR bytes; ``position`` etc. are (n, m) arrays in ``names`` order."""
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, self.stamp_offset, sec, nanosec)
        view = self._view(buf)
        view[self._index[0]] = position
        view[self._index[1]] = velocity
        view[self._index[2]] = acceleration
        return bytes(buf)

    def matches(self, raw: bytes) -> bool:
        if len(raw) != len(self.template) or raw[1] != 1:
            return False
        return bool(np.array_equal(np.frombuffer(raw, dtype=np.uint8)[self._fixed], self._fixed_bytes))

    def stamp(self, raw: bytes) -> tuple[int, int]:
        return _STAMP.unpack_from(raw, self.stamp_offset)

    def decode(self, raw: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration), each (n, m), of a matching message."""
        view = self._view(raw)
        return view[self._index[0]], view[self._index[1]], view[self._index[2]]

    def _check_against_rclpy(self) -> None:
        from trajectory_msgs.msg import JointTrajectory

        m = len(self.names)
        values = np.arange(3 * self.n * m, dtype=float).reshape(3, self.n, m) + 0.5
        raw = self.encode(7, 11, *values)
        msg = deserialize_message(raw, JointTrajectory)
        ok = (list(msg.joint_names) == self.names and len(msg.points) == self.n and msg.header.frame_id == self.frame_id
              and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 11))
        ok = ok and all(list(p.positions) == values[0, i].tolist() and list(p.accelerations) == values[2, i].tolist()
                        and (p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec) == i * self.ts_ns
                        and not len(p.effort) for i, p in enumerate(msg.points))
        ok = ok and self.matches(serialize_message(msg)[:len(self.template)])
        if not ok:
            raise RuntimeError("the computed JointTrajectory layout disagrees with rclpy's serializer")


def trajectory_message(names, k0_ns: int, ts_ns: int, position, velocity, acceleration, frame_id: str = ""):
    """The same block as a JointTrajectory object (for a layout-independent path and tests)."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=list(names))
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k0_ns, 1_000_000_000)
    msg.points = [JointTrajectoryPoint(positions=q, velocities=v, accelerations=a,
                                       time_from_start=Duration(sec=s, nanosec=ns))
                  for (q, v, a, (s, ns)) in zip(np.asarray(position).tolist(), np.asarray(velocity).tolist(),
                                               np.asarray(acceleration).tolist(),
                                               (divmod(i * ts_ns, 1_000_000_000) for i in range(len(position))))]
    return msg


class TrajectoryDecoder:
    """Blocks of ``axis_reference`` from raw CDR: ``decode(raw)`` -> (stamp ns, joint names,
    position, velocity, acceleration (n, m) arrays). Layouts of the blocks seen so far are kept
    by message size; anything else is deserialized by rclpy (and its layout learnt if it is a
    lockstep block: time_from_start = i Ts)."""

    def __init__(self, ts_ns: int):
        self.ts_ns = int(ts_ns)
        self._layouts: dict[int, JointTrajectoryLayout] = {}

    def decode(self, raw: bytes):
        layout = self._layouts.get(len(raw))
        if layout is not None and layout.matches(raw):
            sec, nanosec = layout.stamp(raw)
            return (sec * 1_000_000_000 + nanosec, layout.names, *layout.decode(raw))
        from trajectory_msgs.msg import JointTrajectory

        msg = deserialize_message(raw, JointTrajectory)
        names, n = list(msg.joint_names), len(msg.points)
        arrays = tuple(np.array([getattr(p, f) for p in msg.points], dtype=float).reshape(n, -1)
                       for f in ("positions", "velocities", "accelerations"))
        if n and all(a.shape == (n, len(names)) for a in arrays):
            candidate = JointTrajectoryLayout(names, n, self.ts_ns, msg.header.frame_id)
            if candidate.matches(raw):
                self._layouts[len(raw)] = candidate
        stamp = msg.header.stamp
        return (stamp.sec * 1_000_000_000 + stamp.nanosec, names, *arrays)
