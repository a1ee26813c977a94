"""Batch decoding of the per-sample messages (PoseStamped, JointState) straight from their CDR
bytes into arrays.

A run records thousands of messages per stream whose layout never changes (same frame id, same
joint names, same array lengths), so their fields sit at the same byte offsets. The layout is
read once per group of equal-length messages from its first message (XCDR1 little endian:
alignment relative to the payload after the 4-byte encapsulation header, a string is a uint32
length with the terminating NUL then its bytes, a sequence a uint32 count then its elements, the
first element aligned to its size); every length field of the layout is then checked on every
message of the group, and the fields are read for the whole group at once with numpy. A message
that does not fit (another encapsulation, another layout) is reported back for per-message
deserialization, so the result never depends on the fast path.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

__all__ = ["Batch", "Trajectory", "decode_joint_states", "decode_poses", "decode_trajectory"]

_HEAD = 4                       # encapsulation header before the CDR payload
_LE = b"\x00\x01"               # CDR, little endian


@dataclass(frozen=True)
class Batch:
    """Decoded messages: ``index`` (n,) positions in the input list, ``stamp_ns`` (n,) int64,
    ``values`` (n, width) float64, ``names`` (n,) tuple of joint names per message (JointState),
    ``counts`` the length of each float64 array of the type (the same for every decoded message;
    values holds them side by side), ``fallback``: input positions that need per-message
    deserialization."""

    index: np.ndarray
    stamp_ns: np.ndarray
    values: np.ndarray
    names: tuple
    counts: tuple
    fallback: tuple

    def field(self, i: int) -> np.ndarray:
        """(n, counts[i]) values of the i-th float64 array."""
        start = sum(self.counts[:i])
        return self.values[:, start:start + self.counts[i]]


class _Layout:
    """Offsets in one message: ``checks`` (offset, uint32 value) that fix the layout, ``doubles``
    (offset, count) runs of float64 to read, ``names`` joint names (JointState)."""

    def __init__(self, data: bytes):
        if data[:2] != _LE:
            raise ValueError("not little-endian CDR")
        self.data = data
        self.p = 8                                  # after header.stamp (int32 sec, uint32 nanosec)
        self.checks: list[tuple[int, int]] = []
        self.doubles: list[tuple[int, int]] = []
        self.counts: list[int] = []
        self.names: list[str] = []
        self.name_bytes: list[tuple[int, int]] = []     # (offset, length) of each name's characters

    def _align(self, size: int) -> None:
        self.p += -self.p % size

    def uint32(self, check: bool = True) -> int:
        self._align(4)
        value = struct.unpack_from("<I", self.data, _HEAD + self.p)[0]
        if check:
            self.checks.append((_HEAD + self.p, value))
        self.p += 4
        return value

    def string(self, name: bool = False) -> str:
        n = self.uint32()
        raw = self.data[_HEAD + self.p:_HEAD + self.p + n]
        if len(raw) != n or n == 0 or raw[-1:] != b"\x00":
            raise ValueError("malformed string")
        if name:
            self.name_bytes.append((_HEAD + self.p, n))
        self.p += n
        return raw[:-1].decode("utf-8")

    def float64s(self, n: int) -> None:
        self.counts.append(n)
        if n:
            self._align(8)
            self.doubles.append((_HEAD + self.p, n))
            self.p += 8 * n
        if _HEAD + self.p > len(self.data):
            raise ValueError("message too short for its layout")


def _pose_layout(data: bytes) -> _Layout:
    layout = _Layout(data)
    layout.string()                                 # header.frame_id
    layout.float64s(7)                              # position x, y, z; orientation x, y, z, w
    return layout


def _joint_state_layout(data: bytes) -> _Layout:
    layout = _Layout(data)
    layout.string()
    layout.names = [layout.string(name=True) for _ in range(layout.uint32())]
    for _ in range(3):                              # position, velocity, effort
        layout.float64s(layout.uint32())
    return layout


def _decode(messages: list[bytes], layout_of) -> Batch:
    parts = []                                      # (input positions, rows, layout) of one layout each
    fallback: list[int] = []
    pending = list(range(len(messages)))
    while pending:                                  # each round settles at least the first of each group
        groups: dict[int, list[int]] = {}
        for i in pending:
            groups.setdefault(len(messages[i]), []).append(i)
        pending = []
        for length, members in groups.items():
            try:
                layout = layout_of(messages[members[0]])
            except (ValueError, struct.error, UnicodeDecodeError):
                fallback.append(members[0])
                pending.extend(members[1:])
                continue
            members = np.asarray(members)
            rows = np.frombuffer(b"".join(messages[i] for i in members), dtype=np.uint8).reshape(members.size, length)
            ok = np.all(rows[:, :2] == np.frombuffer(_LE, dtype=np.uint8), axis=1)
            for offset, value in layout.checks:
                ok &= rows[:, offset:offset + 4].copy().view("<u4")[:, 0] == value
            # another layout of the same length (frame ids "" and "w" pad alike): the next round
            # reads its own layout from the first of them
            pending.extend(members[~ok].tolist())
            members, rows = members[ok], rows[ok]
            if not layout.name_bytes:
                parts.append((members, rows, layout))
                continue
            # equal layouts may name different joints (one JointState per axis): split by the names
            columns = np.concatenate([np.arange(o, o + n) for o, n in layout.name_bytes])
            _, first, inverse = np.unique(rows[:, columns], axis=0, return_index=True, return_inverse=True)
            for j, row in enumerate(first):
                same = inverse.reshape(-1) == j
                parts.append((members[same], rows[same], layout_of(messages[members[row]])))
    if not parts:
        return Batch(np.empty(0, dtype=int), np.empty(0, dtype=np.int64), np.empty((0, 0)), (), (), tuple(fallback))
    # one set of array lengths for the batch (that of most messages); others go per message
    sizes: dict[tuple, int] = {}
    for index, _, layout in parts:
        sizes[tuple(layout.counts)] = sizes.get(tuple(layout.counts), 0) + index.size
    counts = max(sizes, key=sizes.get)
    index, stamps, values, names = [], [], [], []
    for members, rows, layout in parts:
        if tuple(layout.counts) != counts:
            fallback.extend(members.tolist())
            continue
        block = np.empty((members.size, sum(counts)))
        column = 0
        for offset, n in layout.doubles:
            block[:, column:column + n] = rows[:, offset:offset + 8 * n].copy().view("<f8")
            column += n
        index.append(members)
        stamps.append(rows[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64) * 1_000_000_000
                      + rows[:, 8:12].copy().view("<u4")[:, 0])
        values.append(block)
        names.extend([tuple(layout.names)] * members.size)
    index = np.concatenate(index)
    order = np.argsort(index, kind="stable")
    return Batch(index[order], np.concatenate(stamps)[order], np.vstack(values)[order],
                 tuple(names[i] for i in order), counts, tuple(sorted(fallback)))


def decode_poses(messages: list[bytes]) -> Batch:
    """geometry_msgs/PoseStamped: values (n, 7) = position x, y, z, orientation x, y, z, w."""
    return _decode(messages, _pose_layout)


def decode_joint_states(messages: list[bytes]) -> Batch:
    """sensor_msgs/JointState: ``field(0)``, ``field(1)``, ``field(2)`` = position, velocity,
    effort (n, counts[i])."""
    return _decode(messages, _joint_state_layout)


@dataclass(frozen=True)
class Trajectory:
    """One trajectory_msgs/JointTrajectory: stamp_ns, joint names, per point (P, n) positions,
    velocities, accelerations (empty (P, 0) where a point has none) and time_from_start_ns (P,)."""

    stamp_ns: int
    names: tuple
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    time_from_start_ns: np.ndarray


def decode_trajectory(data: bytes) -> Trajectory:
    """One JointTrajectory from its CDR bytes (per message: the points vary in number);
    ValueError if it does not parse (then deserialize it with rclpy)."""
    try:
        return _trajectory(data)
    except (struct.error, UnicodeDecodeError) as error:
        raise ValueError(f"not a JointTrajectory in little-endian CDR: {error}") from None


def _trajectory(data: bytes) -> Trajectory:
    layout = _Layout(data)
    sec, nanosec = struct.unpack_from("<iI", data, _HEAD)
    layout.string()
    names = tuple(layout.string() for _ in range(layout.uint32(check=False)))
    count = layout.uint32(check=False)
    arrays = [[], [], []]
    time_ns = np.empty(count, dtype=np.int64)
    for i in range(count):
        for field in range(4):                      # positions, velocities, accelerations, effort
            n = layout.uint32(check=False)
            if n:
                layout._align(8)
                start = _HEAD + layout.p
                if start + 8 * n > len(data):
                    raise ValueError("message too short for its points")
                if field < 3:
                    arrays[field].append(np.frombuffer(data, dtype="<f8", count=n, offset=start))
                layout.p += 8 * n
            elif field < 3:
                arrays[field].append(np.empty(0))
        layout._align(4)
        t_sec, t_nanosec = struct.unpack_from("<iI", data, _HEAD + layout.p)
        layout.p += 8
        time_ns[i] = t_sec * 1_000_000_000 + t_nanosec
    stacked = []
    for field in arrays:
        widths = {a.size for a in field}
        if len(widths) > 1:
            raise ValueError("points of unequal lengths")
        stacked.append(np.vstack(field) if field else np.empty((0, 0)))
    return Trajectory(sec * 1_000_000_000 + nanosec, names, *stacked, time_ns)
