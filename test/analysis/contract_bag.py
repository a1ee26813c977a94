"""Bags of the interface contract written from arrays, with messages serialized by rosbags (an
independent CDR implementation, not the rclpy code the extractor deserializes with)."""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field

import numpy as np
from rosbags.typesys import Stores, get_typestore

from nurbs_cnc.bag import units
from nurbs_cnc.bag.writer import BagWriter, TopicInfo, WriterOptions
from nurbs_cnc.core.kinematics.quaternion import quaternion_from_axis

NS = 1_000_000_000
WALL0 = 1_700_000_000 * NS
_STORE = get_typestore(Stores.ROS2_JAZZY)
T = _STORE.types


def _time(ns: int):
    return T["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)


def _duration(ns: int):
    return T["builtin_interfaces/msg/Duration"](sec=ns // NS, nanosec=ns % NS)


def _header(ns: int, frame: str = "workpiece"):
    return T["std_msgs/msg/Header"](stamp=_time(ns), frame_id=frame)


def _cdr(message, type_name: str) -> bytes:
    return bytes(_STORE.serialize_cdr(message, type_name))


def pose_stamped(ns: int, position, axis) -> bytes:
    qx, qy, qz, qw = quaternion_from_axis(*(float(a) for a in axis))
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=float(position[0]), y=float(position[1]), z=float(position[2])),
        orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))
    return _cdr(T["geometry_msgs/msg/PoseStamped"](header=_header(ns), pose=pose), "geometry_msgs/msg/PoseStamped")


def joint_state(ns: int, names, position=(), velocity=(), effort=()) -> bytes:
    message = T["sensor_msgs/msg/JointState"](header=_header(ns, "machine"), name=list(names),
                                              position=np.asarray(position, dtype=float),
                                              velocity=np.asarray(velocity, dtype=float),
                                              effort=np.asarray(effort, dtype=float))
    return _cdr(message, "sensor_msgs/msg/JointState")


def trajectory(ns: int, names, ts_ns: int, q, v, a) -> bytes:
    points = [T["trajectory_msgs/msg/JointTrajectoryPoint"](
        positions=np.asarray(q[i], dtype=float), velocities=np.asarray(v[i], dtype=float),
        accelerations=np.asarray(a[i], dtype=float), effort=np.zeros(0), time_from_start=_duration(i * ts_ns))
        for i in range(len(q))]
    message = T["trajectory_msgs/msg/JointTrajectory"](header=_header(ns, "machine"), joint_names=list(names),
                                                        points=points)
    return _cdr(message, "trajectory_msgs/msg/JointTrajectory")


def string(text: str) -> bytes:
    return _cdr(T["std_msgs/msg/String"](data=text), "std_msgs/msg/String")


def diagnostic(ns: int, level: int, name: str, message: str, **values) -> bytes:
    status = T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=level, name=name, message=message, hardware_id="nurbs_cnc",
        values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v)) for k, v in values.items()])
    return _cdr(T["diagnostic_msgs/msg/DiagnosticArray"](header=_header(ns, ""), status=[status]),
                "diagnostic_msgs/msg/DiagnosticArray")


@dataclass
class RunArrays:
    """What a run publishes, per sample k (t_k = k Ts)."""

    axis_names: tuple
    sample_time: float
    axis_reference: np.ndarray
    axis_reference_velocity: np.ndarray
    axis_reference_acceleration: np.ndarray
    measured: np.ndarray
    measured_velocity: np.ndarray
    effort: np.ndarray
    tool_reference: np.ndarray
    tool_reference_axis: np.ndarray
    tool_position: np.ndarray
    tool_axis: np.ndarray
    documents: dict = field(default_factory=dict)   # topic suffix -> JSON text
    run_states: list = field(default_factory=list)

    @classmethod
    def from_offline(cls, result, program, config) -> "RunArrays":
        from nurbs_cnc.io.feed_document import FeedDocument
        from nurbs_cnc.pipeline.program import feed_limits

        machine = program.machine
        feed = FeedDocument(profile=program.profile, limits=feed_limits(machine, config).to_dict(),
                            schedule=program.schedule or None,
                            source={"id": str(program.toolpath.source.get("id")), "machine": machine.name})
        n = result.time.size
        return cls(tuple(result.axis_names), machine.sample_time, result.axis_reference, result.axis_reference_velocity,
                   result.axis_reference_acceleration, result.measured, result.measured_velocity, result.effort,
                   result.tool_reference, result.tool_reference_axis, result.tool_position, result.tool_axis,
                   documents={"toolpath": program.toolpath.to_json(), "feed_profile": feed.to_json()},
                   run_states=[{"node": "interpolator", "state": "done", "run": 1, "steps": n,
                                "branch": config.branch},
                               {"node": "drive_plant", "state": "done", "run": 1, "steps": n, "k": n - 1,
                                "machine": machine.name}])


def write_contract_bag(path, run: RunArrays, *, rtf: float = 2.0, namespace: str = "/cnc", points: int = 50,
                       chunk_size: int = 64 * 1024, skip: set = frozenset(), roles=None, cycles: int = 1,
                       cycle_offset_mm: float = 0.0, si: bool = False, machine=None) -> None:
    """A bag as the node graph records it: latched documents first, then per sample k the tool
    reference, the axis references (``points`` per message, sent ahead), the joint state, one
    effort per axis and the tool state; receive times advance ``1/rtf`` wall s per simulated s.
    ``skip``: (role, k) pairs left out; ``roles``: the stream roles to write (default all);
    ``cycles``: cycle starts in the same graph, cycle c's measured positions moved by
    c * ``cycle_offset_mm``. ``si``: the messages in m and rad and the bag's custom_data saying so, as
    the graph records since the messages went SI (``machine`` gives the axes' units); otherwise mm,
    with no units key, as the graph recorded before."""
    custom = {}
    if si:
        scales = units.machine_scales(machine)
        run = dataclasses.replace(run, **{name: units.to_si(getattr(run, name), scales) for name in (
            "axis_reference", "axis_reference_velocity", "axis_reference_acceleration", "measured",
            "measured_velocity")}, tool_reference=units.to_si(run.tool_reference),
            tool_position=units.to_si(run.tool_position))
        custom = units.custom_data()
    roles = set(roles or ("tool_reference", "axis_reference", "joint_states", "axis_effort", "tool_state",
                          "diagnostics"))
    types = {"tool_reference": "geometry_msgs/msg/PoseStamped", "axis_reference": "trajectory_msgs/msg/JointTrajectory",
             "joint_states": "sensor_msgs/msg/JointState", "axis_effort": "sensor_msgs/msg/JointState",
             "tool_state": "geometry_msgs/msg/PoseStamped", "clock": "rosgraph_msgs/msg/Clock"}
    options = WriterOptions(chunk_size=chunk_size, chunk_interval=None, custom_data=custom)
    with BagWriter(path, options) as writer:
        topic = {}
        for suffix in list(run.documents) + ["run_state"]:
            topic[suffix] = f"{namespace}/{suffix}"
            writer.add_topic(TopicInfo(topic[suffix], "std_msgs/msg/String"))
        for role, type_name in types.items():
            if role in roles or role == "clock":
                topic[role] = "/clock" if role == "clock" else f"{namespace}/{role}"
                writer.add_topic(TopicInfo(topic[role], type_name))
        if "diagnostics" in roles:
            topic["diagnostics"] = "/diagnostics"
            writer.add_topic(TopicInfo("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"))
        log = WALL0
        for suffix, text in run.documents.items():
            writer.write(topic[suffix], string(text), log)
            log += 1000
        for cycle in range(cycles):
            log = _write_cycle(writer, run, topic, roles, skip, rtf, points, log, cycle + 1,
                               cycle * cycle_offset_mm) + NS // 10     # 0.1 s to the next cycle start


def _write_cycle(writer, run, topic, roles, skip, rtf, points, log, number, offset_mm) -> int:
    """One cycle (run ``number``, simulated time from 0 again) from wall time ``log``; the
    measured positions moved by ``offset_mm`` (to tell cycles apart). Returns the last log time."""
    names = run.axis_names
    ts_ns = int(round(run.sample_time * NS))
    n = run.axis_reference.shape[0]
    measured = run.measured + offset_mm
    for state in run.run_states:
        writer.write(topic["run_state"], string(json.dumps({**state, "state": "running", "run": number})), log)
        log += 1000
    start = log

    def wall(k: int, offset: int) -> int:
        return start + NS // 1000 + int(round(k * ts_ns / rtf)) + offset

    for k in range(n):
        t = k * ts_ns
        if "tool_reference" in roles and ("tool_reference", k) not in skip:
            writer.write(topic["tool_reference"],
                         pose_stamped(t, run.tool_reference[k], run.tool_reference_axis[k]), wall(k, 1))
        if "axis_reference" in roles and k % points == 0:
            k1 = min(n, k + points)
            writer.write(topic["axis_reference"],
                         trajectory(t, names, ts_ns, run.axis_reference[k:k1], run.axis_reference_velocity[k:k1],
                                    run.axis_reference_acceleration[k:k1]), wall(k, 2))
        writer.write(topic["clock"], _cdr(T["rosgraph_msgs/msg/Clock"](clock=_time(t)), "rosgraph_msgs/msg/Clock"),
                     wall(k, 3))
        if "joint_states" in roles and ("joint_states", k) not in skip:
            held = run.effort[k - 1] if k > 0 else np.zeros(len(names))
            writer.write(topic["joint_states"], joint_state(t, names, measured[k], run.measured_velocity[k],
                                                            held), wall(k, 4))
        if "axis_effort" in roles:
            for i, name in enumerate(names):
                if ("axis_effort", k) not in skip:
                    writer.write(topic["axis_effort"], joint_state(t, [name], effort=[run.effort[k, i]]),
                                 wall(k, 5 + i))
        if "tool_state" in roles and ("tool_state", k) not in skip:
            writer.write(topic["tool_state"], pose_stamped(t, run.tool_position[k] + offset_mm, run.tool_axis[k]),
                         wall(k, 20))
        if "diagnostics" in roles and k % 1000 == 999:
            writer.write(topic["diagnostics"], diagnostic(t, 0, "drive_plant: real time", "running",
                                                          real_time_factor=f"{rtf:.3f}"), wall(k, 30))
    end = wall(n, 0)
    for state in run.run_states:
        writer.write(topic["run_state"], string(json.dumps({**state, "run": number})), end)
        end += 1000
    if "diagnostics" in roles:
        writer.write(topic["diagnostics"], diagnostic((n - 1) * ts_ns, 1, "drive_plant: limits",
                                                      "jerk limit exceeded on x"), end)
    return end
