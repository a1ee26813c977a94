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
