"""A recorded bag -> :class:`RunData`.

Topics of the interface contract (namespace ``/cnc`` by default, found by name suffix and type):
tool_reference and tool_state (geometry_msgs/PoseStamped, stamp t_k), axis_reference
(trajectory_msgs/JointTrajectory, stamp = t of the first point, time_from_start = i Ts),
axis_effort (sensor_msgs/JointState, name = [axis], stamp = the answered step), joint_states
(encoder positions, stamp t_k), the latched std_msgs/String documents (toolpath, feed_profile,
run_state, told apart by their content) and /diagnostics.

Messages are deserialized with ``rclpy.serialization`` (no rclpy.init: nothing joins a ROS
graph). Samples are placed by their stamps, k = t / Ts exactly (integer nanoseconds); the run is
the contiguous block of samples that every stream holds. The actual axis positions are the
inverse kinematics of tool_state (the forward kinematics of the true axes), checked against the
encoders to within their resolution; without tool_state, the encoders themselves.
"""
from __future__ import annotations

import importlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nurbs_cnc.analysis.data import Coverage, DiagnosticEvent, RunData
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.core.kinematics.quaternion import axis_from_quaternion
from nurbs_cnc.core.machine import Machine, load_machine

__all__ = ["ROLES", "BagRun", "extract_run", "resolve_topics"]

#: role -> message type; the first five make up the run.
ROLES = {
    "tool_reference": "geometry_msgs/msg/PoseStamped",
    "axis_reference": "trajectory_msgs/msg/JointTrajectory",
    "axis_effort": "sensor_msgs/msg/JointState",
    "joint_states": "sensor_msgs/msg/JointState",
    "tool_state": "geometry_msgs/msg/PoseStamped",
    "diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
REQUIRED = ("tool_reference", "axis_reference", "joint_states")
DOCUMENT_TYPE = "std_msgs/msg/String"
NS = 1_000_000_000


@dataclass
class BagRun:
    """What a bag holds about a run before alignment: per-stream samples keyed by k."""

    path: Path
    topics: dict
    complete: bool
    damage: str | None
    bytes_read: int | None
    file_bytes: int | None
    documents: dict = field(default_factory=dict)
    run_states: list = field(default_factory=list)
    diagnostics: list = field(default_factory=list)


def _message_class(type_name: str):
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def resolve_topics(topics: dict, namespace: str | None = None) -> dict[str, str]:
    """role -> topic name. With ``namespace`` the topics are ``{namespace}/{role}``
    (diagnostics also ``/diagnostics``); without, the one topic of the right type whose name ends
    in ``/{role}``. InputError if a required role is missing or ambiguous."""
    found = {}
    for role, type_name in ROLES.items():
        if namespace is not None:
            ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
            candidates = [n for n in (f"{ns}/{role}", f"/{role}") if n in topics and topics[n].type == type_name]
            candidates = candidates[:1]
        else:
            candidates = sorted(n for n, t in topics.items() if n.rsplit("/", 1)[-1] == role and t.type == type_name)
        if len(candidates) > 1:
            raise InputError(f"the bag has several {role} topics {candidates}; choose one with --namespace")
        if candidates:
            found[role] = candidates[0]
        elif role in REQUIRED:
            where = f"{namespace}/{role}" if namespace is not None else f"*/{role}"
            raise InputError(f"the bag has no {where} topic of type {type_name}, which a run report needs; "
                             f"its topics: {sorted(topics)}")
    return found


def _read(path, namespace: str | None) -> tuple[BagRun, dict]:
    from rclpy.serialization import deserialize_message

    from nurbs_cnc.bag.reader import BagReader

    reader = BagReader(path)
    roles = resolve_topics(reader.topics, namespace)
    documents = [n for n, t in reader.topics.items() if t.type == DOCUMENT_TYPE]
    scan = reader.scan_result
    run = BagRun(path=reader.bag_dir, topics=roles, complete=reader.complete, damage=reader.damage,
                 bytes_read=None if scan is None else scan.valid_bytes,
                 file_bytes=reader.mcap_path.stat().st_size)
    role_of = {topic: role for role, topic in roles.items()}
    classes = {topic: _message_class(reader.topics[topic].type) for topic in list(roles.values()) + documents}
    raw = {role: [] for role in roles}
    for message in reader.messages(topics=list(roles.values()) + documents):
        msg = deserialize_message(message.data, classes[message.topic])
        role = role_of.get(message.topic)
        if role is None:
            _document(run, msg.data, message.topic)
        else:
            raw[role].append((msg, message.log_time_ns))
    return run, raw


def _document(run: BagRun, text: str, topic: str) -> None:
    try:
        data = json.loads(text)
    except ValueError:
        return
    if not isinstance(data, dict):
        return
    fmt = data.get("format")
    if fmt in ("nurbs_cnc.toolpath", "nurbs_cnc.feed_profile"):
        run.documents[fmt] = (text, topic)        # latched: the last one describes the run
    elif "state" in data:
        run.run_states.append(data)


def _stamp_ns(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


class _Stream:
    """Rows of one stream keyed by sample index; the first message of a k wins (a re-sent
    joint state during the start-up handshake repeats it)."""

    def __init__(self, name: str, width: int):
        self.name = name
        self.rows: dict[int, tuple] = {}
        self.wall: dict[int, int] = {}
        self.width = width

    def put(self, k: int, row, wall_ns: int | None = None) -> None:
        if k not in self.rows:
            self.rows[k] = tuple(row)
            if wall_ns is not None:
                self.wall[k] = wall_ns

    def dense(self, k0: int, n: int) -> np.ndarray:
        return np.array([self.rows[k] for k in range(k0, k0 + n)], dtype=float).reshape(n, self.width)


def _sample(t_ns: int, ts_ns: int, topic: str) -> int:
    k, rest = divmod(t_ns, ts_ns)
    if rest:
        raise InputError(f"{topic}: stamp {t_ns} ns is not a multiple of the sample time {ts_ns} ns "
                         "(wrong machine, or not a nurbs_cnc run?)")
    return k


def _axis_index(names, axes: tuple[str, ...], topic: str) -> list[int]:
    missing = [a for a in axes if a not in names]
    if missing:
        raise InputError(f"{topic}: joint names {list(names)} lack axes {missing} of the machine {axes}")
    return [list(names).index(a) for a in axes]


def _streams(raw: dict, topics: dict, machine: Machine) -> dict[str, _Stream]:
    ts_ns = int(round(machine.sample_time * NS))
    axes = machine.axis_names
    n = len(axes)
    out = {}
    for role in ("tool_reference", "tool_state"):
        if role not in raw:
            continue
        stream = out[role] = _Stream(role, 6)
        for msg, _ in raw[role]:
            p, o = msg.pose.position, msg.pose.orientation
            k = _sample(_stamp_ns(msg.header.stamp), ts_ns, topics[role])
            stream.put(k, (p.x, p.y, p.z) + axis_from_quaternion(o.x, o.y, o.z, o.w))
    stream = out["axis_reference"] = _Stream("axis_reference", 3 * n)
    for msg, _ in raw["axis_reference"]:
        index = _axis_index(msg.joint_names, axes, topics["axis_reference"])
        t0 = _stamp_ns(msg.header.stamp)
        for point in msg.points:
            k = _sample(t0 + _stamp_ns(point.time_from_start), ts_ns, topics["axis_reference"])
            q, v, a = point.positions, point.velocities, point.accelerations
            if len(v) != len(q) or len(a) != len(q):
                raise InputError(f"{topics['axis_reference']}: the point for sample {k} lacks velocities or "
                                 "accelerations (the servos' feedforward); a run report needs them")
            stream.put(k, [q[i] for i in index] + [v[i] for i in index] + [a[i] for i in index])
    stream = out["joint_states"] = _Stream("joint_states", 2 * n)
    held = _Stream("joint_effort", n)
    for msg, log_ns in raw["joint_states"]:
        index = _axis_index(msg.name, axes, topics["joint_states"])
        k = _sample(_stamp_ns(msg.header.stamp), ts_ns, topics["joint_states"])
        velocity = [msg.velocity[i] for i in index] if len(msg.velocity) == len(msg.name) else [math.nan] * n
        stream.put(k, [msg.position[i] for i in index] + velocity, log_ns)
        if len(msg.effort) == len(msg.name) and k > 0:
            held.put(k - 1, [msg.effort[i] for i in index])     # held over [t_k-1, t_k)
    if "axis_effort" in raw:
        efforts: dict[int, dict[str, float]] = {}
        for msg, _ in raw["axis_effort"]:
            k = _sample(_stamp_ns(msg.header.stamp), ts_ns, topics["axis_effort"])
            row = efforts.setdefault(k, {})
            for name, value in zip(msg.name, msg.effort):
                row.setdefault(name, value)
        stream = out["axis_effort"] = _Stream("axis_effort", n)
        for k, row in efforts.items():
            if all(a in row for a in axes):
                stream.put(k, [row[a] for a in axes])
    if "axis_effort" not in out or not out["axis_effort"].rows:
        out["axis_effort"] = held
    return out


def _common_block(streams: dict[str, _Stream]) -> tuple[int, int, tuple]:
    """(k0, n, gaps): the contiguous samples every stream holds, from the latest first sample."""
    starts = [min(s.rows) for s in streams.values() if s.rows]
    if len(starts) < len(streams):
        empty = [s.name for s in streams.values() if not s.rows]
        raise InputError(f"no samples on {', '.join(empty)}: nothing to report")
    k0 = max(starts)
    gaps = []
    n = None
    for s in streams.values():
        k = k0
        while k in s.rows:
            k += 1
        if k <= max(s.rows):
            gaps.append((s.name, k))
        n = k - k0 if n is None else min(n, k - k0)
    return k0, n, tuple(gaps)


def _resolution(machine: Machine) -> np.ndarray:
    raw = machine.plant.get("encoder_resolution", 0.0) if machine.plant else 0.0
    if isinstance(raw, dict):
        return np.array([float(raw.get(a, 0.0)) for a in machine.axis_names])
    return np.full(len(machine.axis_names), float(raw or 0.0))


def _actual(machine: Machine, tool: np.ndarray | None, encoder: np.ndarray) -> tuple[np.ndarray, str, str | None]:
    """(actual positions, source, note)."""
    if tool is None:
        return encoder, "encoder", "no tool_state: actual axes are the (quantized) encoder positions"
    kin = kinematics_for(machine)
    q = kin.inverse(tool[:, :3], tool[:, 3:], branch="auto", previous=encoder[0], path=True,
                    check_strokes=False).Q
    tolerance = 0.5 * _resolution(machine) + 1e-9 * np.maximum(1.0, np.abs(encoder).max(axis=0))
    off = np.abs(q - encoder) > tolerance
    if off.any():
        k, i = np.argwhere(off)[0]
        return encoder, "encoder", (f"tool_state disagrees with the encoders (axis {machine.axis_names[i]} at "
                                    f"sample {k}: {q[k, i]!r} vs {encoder[k, i]!r}); actual axes are the encoder "
                                    "positions")
    return q, "tool_state", None


def _machine(machine, run: BagRun) -> Machine:
    if isinstance(machine, Machine):
        return machine
    if machine is not None:
        return load_machine(machine)
    for state in reversed(run.run_states):
        if isinstance(state.get("machine"), str):
            return load_machine(state["machine"])
    if "nurbs_cnc.feed_profile" in run.documents:
        source = json.loads(run.documents["nurbs_cnc.feed_profile"][0]).get("source") or {}
        if isinstance(source.get("machine"), str):
            return load_machine(source["machine"])
    raise InputError(f"{run.path}: the bag does not say which machine ran (no run_state or feed profile naming "
                     "it); pass --machine NAME")


def _expected(run: BagRun, feed, ts: float) -> tuple[int | None, bool]:
    steps = [s["steps"] for s in run.run_states if isinstance(s.get("steps"), int) and s["steps"] > 0]
    if steps:
        return max(steps), False
    if feed is not None:          # motion samples only; the settle tail is unknown
        return int(math.ceil(feed.duration / ts - 1e-9)) + 1, True
    return None, False


def _diagnostics(raw) -> tuple[DiagnosticEvent, ...]:
    events = []
    for msg, _ in raw or ():
        t = _stamp_ns(msg.header.stamp) / NS
        for status in msg.status:
            level = status.level if isinstance(status.level, int) else int.from_bytes(status.level, "little")
            events.append(DiagnosticEvent(t, level, status.name, status.message,
                                          {kv.key: kv.value for kv in status.values}))
    return tuple(events)


def extract_run(bag, *, machine=None, namespace: str | None = None) -> RunData:
    """:class:`RunData` of the run recorded in ``bag`` (directory or .mcap; a bag whose recorder
    was killed is read up to its last complete chunk). ``machine``: name, path or Machine
    (default: the one the run state or the feed profile names)."""
    from nurbs_cnc.io.feed_document import FeedDocument
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    run, raw = _read(bag, namespace)
    machine = _machine(machine, run)
    streams = _streams(raw, run.topics, machine)
    used = {name: s for name, s in streams.items() if name != "axis_effort" or s.rows}
    k0, n, gaps = _common_block(used)
    if n < 4:
        raise InputError(f"{run.path}: only {n} contiguous samples hold every stream; a report needs at least 4")
    nx = len(machine.axis_names)
    ref = streams["axis_reference"].dense(k0, n)
    joints = streams["joint_states"].dense(k0, n)
    encoder = joints[:, :nx]
    tool_ref = streams["tool_reference"].dense(k0, n)
    tool = streams["tool_state"].dense(k0, n) if "tool_state" in streams else None
    actual, source, note = _actual(machine, tool, encoder)
    if tool is None:
        pose = kinematics_for(machine).forward(actual)
        tool = np.hstack([pose.C, pose.O])
    effort = streams["axis_effort"].dense(k0, n) if used.get("axis_effort") is not None \
        else np.full((n, nx), np.nan)
    time = np.arange(k0, k0 + n) * machine.sample_time
    feed = toolpath = None
    if "nurbs_cnc.feed_profile" in run.documents:
        feed = FeedDocument.from_json(run.documents["nurbs_cnc.feed_profile"][0])
    if "nurbs_cnc.toolpath" in run.documents:
        toolpath = ToolpathDocument.from_json(run.documents["nurbs_cnc.toolpath"][0])
    wall = np.array([streams["joint_states"].wall.get(k, 0) for k in range(k0, k0 + n)], dtype=float) / NS
    expected, lower = _expected(run, feed, machine.sample_time)
    coverage = Coverage(complete=run.complete, samples=n, expected_samples=expected, expected_is_lower_bound=lower,
                        bytes_read=run.bytes_read if not run.complete else run.file_bytes,
                        file_bytes=run.file_bytes, damage=run.damage, gaps=gaps)
    states = {}
    for state in run.run_states:
        states[str(state.get("node", "unknown"))] = state
    return RunData(machine=machine, time=time, axis_reference=ref[:, :nx], axis_reference_velocity=ref[:, nx:2 * nx],
                   axis_reference_acceleration=ref[:, 2 * nx:], actual=actual, effort=effort,
                   tool_reference=tool_ref[:, :3], tool_reference_axis=tool_ref[:, 3:], tool_position=tool[:, :3],
                   tool_axis=tool[:, 3:], actual_source=source, measured=encoder,
                   s=None if feed is None else feed.profile.s(time), wall_time=wall, toolpath=toolpath, feed=feed,
                   run_states=states, diagnostics=_diagnostics(raw.get("diagnostics")), coverage=coverage,
                   source=str(run.path), notes=(note,) if note else ())
