"""A recorded bag -> :class:`RunData`.

Topics of the interface contract (namespace ``/cnc`` by default, found by name suffix and type):
tool_reference and tool_state (geometry_msgs/PoseStamped, stamp t_k), axis_reference
(trajectory_msgs/JointTrajectory, stamp = t of the first point, time_from_start = i Ts),
axis_effort (sensor_msgs/JointState, name = [axis], stamp = the answered step), joint_states
(encoder positions, stamp t_k), the latched std_msgs/String documents (toolpath, feed_profile,
run_state, told apart by their content) and /diagnostics.

Messages are decoded from their CDR bytes by :mod:`nurbs_cnc.bag.cdr` (no rclpy: a run report
needs no ROS installation), in batches where thousands share a layout. Samples are placed by their stamps, k = t / Ts exactly (integer nanoseconds); the run is
the contiguous block of samples that every stream holds. The actual axis positions are the
inverse kinematics of tool_state (the forward kinematics of the true axes), checked against the
encoders to within their resolution; without tool_state, the encoders themselves.

The messages of a bag are SI (m, rad) when its custom_data says ``nurbs_cnc.units: SI``, mm and
rad when it has no such key (bags recorded before the messages went SI); :class:`RunData` is in
mm and rad either way (:mod:`nurbs_cnc.bag.units`).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nurbs_cnc.analysis.data import Coverage, DiagnosticEvent, RunData
from nurbs_cnc.bag import cdr, units
from nurbs_cnc.bag.reader import BagReader
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.core.kinematics.quaternion import axis_from_quaternion
from nurbs_cnc.core.machine import Machine, load_machine
from nurbs_cnc.io.feed_document import FeedDocument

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
NS = cdr.NANOSECONDS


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
    run_state_times: list = field(default_factory=list)    # send time of each run state [ns]
    diagnostics: list = field(default_factory=list)
    units: str = units.MM                                  # of the bag's messages

    def cycles(self) -> list[int]:
        """The run numbers (>= 1) the run states name: one per cycle start in the graph."""
        return sorted({s["run"] for s in self.run_states if isinstance(s.get("run"), int) and s["run"] >= 1})

    def cycle_window(self, cycle: int) -> tuple[float, float]:
        """(after, up to] send times [ns] of cycle ``cycle``'s messages: the boundaries lie
        halfway between one cycle's last run state and the next one's first (the launcher
        cycle-starts only after the last run is done, so nothing of either run falls between)."""
        def times(number):
            return [t for s, t in zip(self.run_states, self.run_state_times) if s.get("run") == number]

        cycles = self.cycles()
        i = cycles.index(cycle)
        low = high = None
        if i > 0:
            low = 0.5 * (max(times(cycles[i - 1])) + min(times(cycle)))
        if i + 1 < len(cycles):
            high = 0.5 * (max(times(cycle)) + min(times(cycles[i + 1])))
        return (-math.inf if low is None else low), (math.inf if high is None else high)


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
    """The run's messages: role -> [(serialized bytes, send time ns)], documents parsed."""
    reader = BagReader(path)
    roles = resolve_topics(reader.topics, namespace)
    documents = [n for n, t in reader.topics.items() if t.type == DOCUMENT_TYPE]
    scan = reader.scan_result
    run = BagRun(path=reader.bag_dir, topics=roles, complete=reader.complete, damage=reader.damage,
                 bytes_read=None if scan is None else scan.valid_bytes,
                 file_bytes=reader.mcap_path.stat().st_size,
                 units=units.bag_units(reader.metadata.custom_data, where=str(reader.bag_dir)))
    role_of = {topic: role for role, topic in roles.items()}
    raw = {role: [] for role in roles}
    for message in reader.messages(topics=list(roles.values()) + documents):
        role = role_of.get(message.topic)
        # the writer's send time: a sample the recorder got late (repaired by a re-send, or a
        # starved recorder) still falls into its own cycle; the log time where a bag has none
        sent = message.publish_time_ns or message.log_time_ns
        if role is None:
            _document(run, _decoded(cdr.read_string, message.data, message.topic), message.topic, sent)
        else:
            raw[role].append((message.data, sent))
    return run, raw


def _document(run: BagRun, text: str, topic: str, log_time_ns: int) -> None:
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
        run.run_state_times.append(log_time_ns)


def _decoded(reader, data: bytes, topic: str):
    """One message through a :mod:`nurbs_cnc.bag.cdr` reader; its error names the topic."""
    try:
        return reader(data)
    except InputError as error:
        raise InputError(f"{topic}: a message does not decode: {error}") from None


class _Stream:
    """Rows (n, width) of one stream at sorted, distinct sample indices ``k``; the first message
    of a k wins (the plant re-sends a joint state while it waits for answers)."""

    def __init__(self, name: str, k, rows, wall=None, width: int | None = None):
        k = np.asarray(k, dtype=np.int64)
        rows = np.asarray(rows, dtype=float).reshape(k.size, -1 if k.size else (width or 0))
        order = np.argsort(k, kind="stable")
        self.name = name
        self.k, first = np.unique(k[order], return_index=True)
        self.rows = rows[order][first]
        self.wall = None if wall is None else np.asarray(wall, dtype=np.int64)[order][first]

    def run_from(self, k0: int) -> tuple[int, int | None]:
        """(contiguous samples from k0, first missing k if samples follow the hole, else None)."""
        i0 = int(np.searchsorted(self.k, k0))
        tail = self.k[i0:] - (k0 + np.arange(self.k.size - i0))
        holes = np.flatnonzero(tail)
        if holes.size == 0:
            return int(tail.size), None
        return int(holes[0]), k0 + int(holes[0])

    def take(self, k0: int, n: int, values=None) -> np.ndarray:
        i0 = int(np.searchsorted(self.k, k0))
        return (self.rows if values is None else values)[i0:i0 + n]


def _samples(stamps_ns: np.ndarray, ts_ns: int, topic: str) -> np.ndarray:
    """k = t / Ts for integer-nanosecond stamps; InputError unless every stamp is a multiple."""
    k, rest = np.divmod(np.asarray(stamps_ns, dtype=np.int64), ts_ns)
    if np.any(rest):
        bad = int(np.asarray(stamps_ns)[np.flatnonzero(rest)[0]])
        raise InputError(f"{topic}: stamp {bad} ns is not a multiple of the sample time {ts_ns} ns "
                         "(wrong machine, or not a nurbs_cnc run?)")
    return k


def _axis_index(names, axes: tuple[str, ...], topic: str) -> list[int]:
    missing = [a for a in axes if a not in names]
    if missing:
        raise InputError(f"{topic}: joint names {list(names)} lack axes {missing} of the machine {axes}")
    return [list(names).index(a) for a in axes]


def _poses(items, topic: str, ts_ns: int) -> _Stream:
    """tool pose stream: rows (x, y, z, unit tool axis) per k, from PoseStamped bytes."""
    datas = [d for d, _ in items]
    batch = cdr.decode_poses(datas)
    stamps, values = list(batch.stamp_ns), [batch.values] if batch.index.size else []
    for i in batch.fallback:
        stamp, _, pose = _decoded(cdr.read_pose_stamped, datas[i], topic)
        stamps.append(stamp)
        values.append(np.array([pose]))
    values = np.vstack(values) if values else np.empty((0, 7))
    # the core's conversion, elementwise on arrays: the same bits as the nodes' per-sample floats
    axis = np.column_stack(axis_from_quaternion(values[:, 3], values[:, 4], values[:, 5], values[:, 6]))
    return _Stream(topic, _samples(np.array(stamps, dtype=np.int64), ts_ns, topic),
                   np.hstack([values[:, :3], axis.reshape(-1, 3)]), width=6)


def _joint_groups(items, topic: str):
    """JointState bytes -> [(positions in items, stamps ns, names, position, velocity, effort)],
    one group per set of joint names (arrays (n, len)); messages off the fast path one by one."""
    datas = [d for d, _ in items]
    batch = cdr.decode_joint_states(datas)
    groups = []
    if batch.index.size:
        names = np.array(["\x00".join(n) for n in batch.names])
        for key in np.unique(names):
            sel = np.flatnonzero(names == key)
            groups.append((batch.index[sel], batch.stamp_ns[sel], batch.names[sel[0]], batch.field(0)[sel],
                           batch.field(1)[sel], batch.field(2)[sel]))
    for i in batch.fallback:
        msg = _decoded(cdr.read_joint_state, datas[i], topic)
        groups.append((np.array([i]), np.array([msg.stamp_ns]), msg.names,
                       *(np.array(a, dtype=float).reshape(1, -1) for a in (msg.position, msg.velocity, msg.effort))))
    return groups


def _joint_states(items, topic: str, axes, ts_ns: int) -> tuple[_Stream, _Stream]:
    """(encoder positions and velocities per k, efforts held over [t_k, t_k+1) from the next state)."""
    n = len(axes)
    k_all, rows, wall, held_k, held = [], [], [], [], []
    logs = np.array([t for _, t in items], dtype=np.int64)
    for index, stamps, names, position, velocity, effort in _joint_groups(items, topic):
        columns = _axis_index(names, axes, topic)
        k = _samples(stamps, ts_ns, topic)
        v = velocity[:, columns] if velocity.shape[1] == len(names) else np.full((k.size, n), math.nan)
        k_all.append(k)
        rows.append(np.hstack([position[:, columns], v]))
        wall.append(logs[index])
        if effort.shape[1] == len(names):
            later = k > 0
            held_k.append(k[later] - 1)
            held.append(effort[later][:, columns])
    cat = (lambda parts, width: np.concatenate(parts) if parts else np.empty((0,) + width))
    states = _Stream("joint_states", cat(k_all, ()), cat(rows, (2 * n,)), cat(wall, ()), width=2 * n)
    return states, _Stream("joint_effort", cat(held_k, ()), cat(held, (n,)), width=n)


def _axis_efforts(items, topic: str, axes, ts_ns: int) -> _Stream:
    """Efforts per k from one JointState per axis (name = [axis], effort = [V]); a sample counts
    once every axis answered it."""
    per_axis: dict[str, list] = {a: [] for a in axes}
    for _, stamps, names, _, _, effort in _joint_groups(items, topic):
        k = _samples(stamps, ts_ns, topic)
        for j, name in enumerate(names):
            if name in per_axis and j < effort.shape[1]:
                per_axis[name].append((k, effort[:, j]))
    streams = [_Stream(a, np.concatenate([k for k, _ in parts]) if parts else np.empty(0, dtype=np.int64),
                       np.concatenate([v for _, v in parts]) if parts else np.empty(0), width=1)
               for a, parts in per_axis.items()]
    common = streams[0].k
    for stream in streams[1:]:
        common = np.intersect1d(common, stream.k, assume_unique=True)
    values = np.column_stack([s.rows[np.searchsorted(s.k, common), 0] for s in streams]) if common.size \
        else np.empty((0, len(axes)))
    return _Stream("axis_effort", common, values, width=len(axes))


def _axis_references(items, topic: str, axes, ts_ns: int) -> _Stream:
    """JointTrajectory points -> rows (q, v, a) per k: k = (stamp + time_from_start) / Ts."""
    k_all, rows = [], []
    for data, _ in items:
        traj = _decoded(cdr.read_trajectory, data, topic)
        if not traj.time_from_start_ns.size:
            continue
        index = _axis_index(traj.names, axes, topic)
        k = _samples(traj.stamp_ns + traj.time_from_start_ns, ts_ns, topic)
        q, v, a = traj.positions, traj.velocities, traj.accelerations
        if v.shape != q.shape or a.shape != q.shape:
            raise InputError(f"{topic}: the points from sample {int(k[0])} lack velocities or accelerations "
                             "(the servos' feedforward); a run report needs them")
        k_all.append(k)
        rows.append(np.hstack([q[:, index], v[:, index], a[:, index]]))
    width = 3 * len(axes)
    return _Stream("axis_reference", np.concatenate(k_all) if k_all else np.empty(0, dtype=np.int64),
                   np.vstack(rows) if rows else np.empty((0, width)), width=width)


def _streams(raw: dict, topics: dict, machine: Machine) -> dict[str, _Stream]:
    ts_ns = cdr.sample_period_ns(machine.sample_time)
    axes = machine.axis_names
    out = {role: _poses(raw[role], topics[role], ts_ns) for role in ("tool_reference", "tool_state") if role in raw}
    out["axis_reference"] = _axis_references(raw["axis_reference"], topics["axis_reference"], axes, ts_ns)
    out["joint_states"], held = _joint_states(raw["joint_states"], topics["joint_states"], axes, ts_ns)
    efforts = _axis_efforts(raw["axis_effort"], topics["axis_effort"], axes, ts_ns) if raw.get("axis_effort") else None
    out["axis_effort"] = efforts if efforts is not None and efforts.k.size else held
    return out


def _common_block(streams: dict[str, _Stream]) -> tuple[int, int, tuple]:
    """(k0, n, gaps): the contiguous samples every stream holds, from the latest first sample."""
    empty = [s.name for s in streams.values() if not s.k.size]
    if empty:
        raise InputError(f"no samples on {', '.join(empty)}: nothing to report")
    k0 = max(int(s.k[0]) for s in streams.values())
    gaps, n = [], None
    for s in streams.values():
        run, hole = s.run_from(k0)
        if hole is not None:
            gaps.append((s.name, hole))
        n = run if n is None else min(n, run)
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


def _machine_units(machine: Machine, ref, joints, tool_ref, tool):
    """The streams of an SI bag in mm and rad: axis references (q, v, a), joint states (q, v),
    the tool tips of the poses (their axes are unit vectors either way)."""
    scales = units.machine_scales(machine)
    ref = units.from_si(ref, np.tile(scales, 3))
    joints = units.from_si(joints, np.tile(scales, 2))
    tips = np.array([units.MM_PER_M] * 3 + [1.0] * 3)
    return ref, joints, units.from_si(tool_ref, tips), None if tool is None else units.from_si(tool, tips)


def _expected(run: BagRun, feed, ts: float) -> tuple[int | None, bool]:
    steps = [s["steps"] for s in run.run_states if isinstance(s.get("steps"), int) and s["steps"] > 0]
    if steps:
        return max(steps), False
    if feed is not None:          # motion samples only; the settle tail is unknown
        return int(math.ceil(feed.duration / ts - 1e-9)) + 1, True
    return None, False


def _diagnostics(raw) -> tuple[DiagnosticEvent, ...]:
    events = []
    for data, _ in raw or ():
        stamp, statuses = _decoded(cdr.read_diagnostics, data, "/diagnostics")
        events.extend(DiagnosticEvent(stamp / NS, s.level, s.name, s.message, s.values) for s in statuses)
    return tuple(events)


def _select_cycle(run: BagRun, raw: dict, cycle: int | None) -> tuple[BagRun, dict, str | None]:
    """Keep one cycle of a bag that recorded several cycle starts (simulated time restarts at
    each, so their samples share stamps): ``cycle``, by default the last."""
    cycles = run.cycles()
    if cycle is not None:
        if isinstance(cycle, bool) or not isinstance(cycle, int) or cycle < 1:
            raise InputError(f"cycle must be an integer >= 1, got {cycle!r}")
        if cycle not in cycles:
            held = f"cycles {cycles}" if cycles else "no cycle start (no run state names a run)"
            raise InputError(f"{run.path}: the bag holds {held}, not cycle {cycle}")
    if len(cycles) <= 1:
        return run, raw, None
    chosen = cycles[-1] if cycle is None else cycle
    low, high = run.cycle_window(chosen)
    raw = {role: [(data, t) for data, t in items if low < t <= high] for role, items in raw.items()}
    kept = [(s, t) for s, t in zip(run.run_states, run.run_state_times) if s.get("run") in (chosen, 0, None)]
    run = dataclasses.replace(run, run_states=[s for s, _ in kept], run_state_times=[t for _, t in kept])
    return run, raw, (f"the bag holds {len(cycles)} cycles (runs {', '.join(map(str, cycles))}); this report "
                      f"covers cycle {chosen} (--cycle N for another)")


def extract_run(bag, *, machine=None, namespace: str | None = None, cycle: int | None = None) -> RunData:
    """:class:`RunData` of the run recorded in ``bag`` (directory or .mcap; a bag whose recorder
    was killed is read up to its last complete chunk). ``machine``: name, path or Machine
    (default: the one the run state or the feed profile names). ``cycle``: which cycle of a
    bag that recorded several cycle starts (default: the last)."""
    from nurbs_cnc.io.program_document import toolpath_or_program
    from nurbs_cnc.pipeline.plant import tool_kinematics

    run, raw = _read(bag, namespace)
    run, raw, cycle_note = _select_cycle(run, raw, cycle)
    machine = _machine(machine, run)
    streams = _streams(raw, run.topics, machine)
    used = {name: s for name, s in streams.items() if name != "axis_effort" or s.k.size}
    k0, n, gaps = _common_block(used)
    if n < 4:
        raise InputError(f"{run.path}: only {n} contiguous samples hold every stream; a report needs at least 4")
    nx = len(machine.axis_names)
    ref = streams["axis_reference"].take(k0, n)
    joints = streams["joint_states"].take(k0, n)
    tool_ref = streams["tool_reference"].take(k0, n)
    tool = streams["tool_state"].take(k0, n) if "tool_state" in streams else None
    if run.units == units.SI:
        ref, joints, tool_ref, tool = _machine_units(machine, ref, joints, tool_ref, tool)
    encoder = joints[:, :nx]
    actual, source, note = _actual(machine, tool, encoder)
    feed = toolpath = None
    if "nurbs_cnc.feed_profile" in run.documents:
        feed = FeedDocument.from_json(run.documents["nurbs_cnc.feed_profile"][0])
    if "nurbs_cnc.toolpath" in run.documents:
        toolpath = toolpath_or_program(run.documents["nurbs_cnc.toolpath"][0])
    if tool is None:
        # an X-Y table's tool at the program's height
        pose = tool_kinematics(machine, toolpath).forward(actual)
        tool = np.hstack([pose.C, pose.O])
    effort = streams["axis_effort"].take(k0, n) if "axis_effort" in used else np.full((n, nx), np.nan)
    time = np.arange(k0, k0 + n) * machine.sample_time
    wall = streams["joint_states"].take(k0, n, streams["joint_states"].wall) / NS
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
                   source=str(run.path), notes=tuple(n for n in (cycle_note, note) if n))
