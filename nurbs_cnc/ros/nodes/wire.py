"""Fixed-layout CDR for the per-step messages (joint_states, axis_effort, tool_reference, tool_state).

Per step and axis the graph exchanges one sensor_msgs/JointState each way; building and parsing
them as rclpy message objects costs more than the controller step itself. Their layout never
changes within a run (same names, same array sizes), so a template computed once from the CDR
rules (and checked against rclpy's serializer) gives the byte offsets of the stamp and of each
float64 array, with the padding zeroed; a message is then written with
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


class _CdrBuilder:
    """Little-endian CDR as rmw_fastrtps writes it, with zeroed padding (rclpy's serializer
    leaves padding uninitialized, so its bytes would carry stale heap contents into every
    published message and bag). Alignment is relative to the payload after the 4-byte
    encapsulation header. ``fixed`` collects the (offset, length) of the bytes that identify a
    layout: lengths, strings, constant fields; never the values or the padding."""

    def __init__(self):
        self.buf = bytearray(b"\x00\x01\x00\x00")
        self.fixed: list[tuple[int, int]] = []

    def align(self, k: int) -> None:
        self.buf.extend(b"\x00" * (-(len(self.buf) - 4) % k))

    def uint32(self, value: int) -> None:
        self.align(4)
        self.fixed.append((len(self.buf), 4))
        self.buf.extend(struct.pack("<I", value))

    def string(self, text: str) -> tuple[int, bytes]:
        """A string: (offset, bytes) of it with its length field."""
        encoded = text.encode() + b"\x00"
        self.uint32(len(encoded))
        at = len(self.buf) - 4
        self.fixed.append((len(self.buf), len(encoded)))
        self.buf.extend(encoded)
        return at, bytes(self.buf[at:])

    def stamp(self, value: tuple[int, int] | None = None) -> int:
        """A builtin_interfaces Time: its offset. ``value`` given: a constant, part of the layout."""
        self.align(4)
        at = len(self.buf)
        if value is not None:
            self.fixed.append((at, 8))
        self.buf.extend(_STAMP.pack(*(value or (0, 0))))
        return at

    def doubles(self, count: int, sequence: bool = True) -> int:
        """``count`` float64 (a sequence: with its length first): the offset of the first."""
        if sequence:
            self.uint32(count)
        if count:
            self.align(8)
        at = len(self.buf)
        self.buf.extend(b"\x00" * (8 * count))
        return at

    def regions(self, raw: bytes) -> list[tuple[int, bytes]]:
        return [(o, bytes(raw[o:o + k])) for o, k in self.fixed]


class JointStateLayout:
    """CDR offsets of a JointState with fixed ``names`` and ``sizes`` = (position, velocity, effort) lengths,
    frame_id empty. Computed from the CDR rules and checked against rclpy's serializer once."""

    def __init__(self, names, sizes=(None, None, None)):
        self.names = list(names)
        n = len(self.names)
        self.sizes = tuple(n if s is None else int(s) for s in sizes)
        if not self.sizes[2]:
            raise ValueError("a JointState layout needs a non-empty effort array (it ends the message)")
        cdr = _CdrBuilder()
        self.stamp_offset = cdr.stamp()
        cdr.string("")
        cdr.uint32(n)
        self.name_regions = [cdr.string(name) for name in self.names]   # (offset, CDR string)
        offsets = [cdr.doubles(size) for size in self.sizes]
        self.offsets = tuple(o if size else None for o, size in zip(offsets, self.sizes))
        self.formats = tuple(struct.Struct(f"<{size}d") for size in self.sizes)
        self.template = bytes(cdr.buf)
        self._regions = cdr.regions(self.template)                     # every length and name
        self._check_against_rclpy()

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
        return all(raw[o:o + len(e)] == e for o, e in self._regions)

    def stamp(self, raw: bytes) -> tuple[int, int]:
        return _STAMP.unpack_from(raw, self.stamp_offset)

    def values(self, raw: bytes, array: int) -> tuple:
        """(position, velocity, effort)[array] of a matching message."""
        return self.formats[array].unpack_from(raw, self.offsets[array])

    def _check_against_rclpy(self) -> None:
        arrays = [np.arange(size, dtype=float) + 0.25 + 10 * a for a, size in enumerate(self.sizes)]
        raw = self.encode(5, 6, *arrays)
        msg = deserialize_message(raw, JointState)
        ok = (list(msg.name) == self.names and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (5, 6)
              and msg.header.frame_id == ""
              and all(list(got) == want.tolist() for got, want in zip((msg.position, msg.velocity, msg.effort), arrays)))
        theirs = serialize_message(msg)[:len(self.template)]   # may hold spare capacity at the end
        ok = ok and self.matches(theirs) and all(
            self.values(theirs, a) == tuple(arrays[a]) for a in range(3) if self.offsets[a] is not None)
        if not ok:
            raise RuntimeError("the computed JointState layout disagrees with rclpy's serializer")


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
    doubles position (x, y, z), orientation (x, y, z, w), which CDR stores contiguously.
    Computed from the CDR rules and checked against rclpy's serializer once."""

    _POSE = struct.Struct("<7d")

    def __init__(self, frame_id: str = ""):
        self.frame_id = frame_id
        cdr = _CdrBuilder()
        self.stamp_offset = cdr.stamp()
        cdr.string(frame_id)
        self.pose_offset = cdr.doubles(7, sequence=False)
        self.template = bytes(cdr.buf)
        self._regions = cdr.regions(self.template)
        self._check_against_rclpy()

    def encode(self, sec: int, nanosec: int, pose) -> bytes:
        """``pose`` = (px, py, pz, qx, qy, qz, qw)."""
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, self.stamp_offset, sec, nanosec)
        self._POSE.pack_into(buf, self.pose_offset, *pose)
        return bytes(buf)

    def matches(self, raw: bytes) -> bool:
        return (len(raw) == len(self.template) and raw[1] == 1
                and all(raw[o:o + len(e)] == e for o, e in self._regions))

    def stamp(self, raw: bytes) -> tuple[int, int]:
        return _STAMP.unpack_from(raw, self.stamp_offset)

    def pose(self, raw: bytes) -> tuple:
        return self._POSE.unpack_from(raw, self.pose_offset)

    def _check_against_rclpy(self) -> None:
        from geometry_msgs.msg import PoseStamped

        pose = tuple(0.5 + i for i in range(7))
        msg = deserialize_message(self.encode(5, 6, pose), PoseStamped)
        p, o = msg.pose.position, msg.pose.orientation
        ok = (msg.header.frame_id == self.frame_id and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (5, 6)
              and (p.x, p.y, p.z, o.x, o.y, o.z, o.w) == pose)
        theirs = serialize_message(msg)[:len(self.template)]
        if not (ok and self.matches(theirs) and self.pose(theirs) == pose):
            raise RuntimeError("the computed PoseStamped layout disagrees with rclpy's serializer")


class JointTrajectoryLayout:
    """CDR of a trajectory_msgs/JointTrajectory block of the lockstep: fixed ``names`` (m axes),
    ``n`` points, point i with positions, velocities and accelerations of m values, no effort,
    time_from_start = i ``ts_ns``; header.frame_id ``frame_id``.

    The byte layout is computed from the CDR rules and checked against rclpy's serializer once
    per layout. ``encode`` writes the (n, m) arrays of a block with one numpy assignment;
    ``decode`` reads them back from any message with the same layout, which ``matches`` tells
    from every length field, name and time_from_start (not the padding, which serializers
    leave uninitialized).
    """

    def __init__(self, names, n: int, ts_ns: int, frame_id: str = ""):
        self.names, self.n, self.ts_ns, self.frame_id = list(names), int(n), int(ts_ns), frame_id
        m = len(self.names)
        cdr = _CdrBuilder()
        self.stamp_offset = cdr.stamp()
        cdr.string(frame_id)
        cdr.uint32(m)
        for name in self.names:
            cdr.string(name)
        cdr.uint32(self.n)
        offsets = np.empty((3, self.n), dtype=np.int64)
        for i in range(self.n):
            for array in range(3):
                offsets[array, i] = cdr.doubles(m)
            cdr.doubles(0)                              # effort
            cdr.stamp(divmod(i * self.ts_ns, 1_000_000_000))
        doubles = offsets[:, :, None] + 8 * np.arange(m)
        if np.any((doubles - 4) % 8):
            raise RuntimeError("JointTrajectory doubles off their 8-byte alignment")
        self.template = bytes(cdr.buf)
        self._index = (doubles - 4) // 8                  # into a float64 view of the payload
        self._fixed = np.concatenate([np.arange(o, o + k) for o, k in cdr.fixed])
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
