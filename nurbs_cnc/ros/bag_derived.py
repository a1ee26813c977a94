"""Topics the recorder derives from what it records, for viewers (Foxglove, PlotJuggler).

* ``/tf`` and ``/tf_static`` (tf2_msgs/TFMessage; no tf2 wheel exists here): what
  robot_state_publisher would publish. On a ``NS/robot_description`` message the URDF's fixed
  joints go to ``/tf_static``; on each ``NS/joint_states`` message the transforms of its movable
  joints, from the recorded encoder positions, go to ``/tf``, stamped with the joint state's stamp,
  so a bag shows the machine moving in Foxglove's 3D panel. A graph that publishes ``/tf``
  itself is recorded as it is and nothing is derived.
* ``NS/tracking_error`` (sensor_msgs/JointState, the axes' names): per axis, the reference of
  ``NS/axis_reference`` minus the encoder position of ``NS/joint_states`` at the same stamp, in
  the joint states' units (m, rad); for every 10th joint state (100 Hz at Ts = 1 ms: enough for a plot,
  and a tenth of the recorder's CPU for it).
* ``NS/tool_error`` (sensor_msgs/JointState, names ``tracking``, ``contour``, ``feed``,
  ``reference_feed``): of ``NS/tool_state`` against ``NS/tool_reference`` at the same stamp, the
  tool tip's distance from its reference [m], its distance from the reference path (the polyline of
  the reference samples within +-``window`` steps: at 1 kHz its chords lie within nanometres of
  the path), and the actual and commanded feed [m/s] (finite differences of consecutive samples); for
  every 10th tool state.

Each derived message is logged at the log time of the message it comes from, so the bag stays
in log-time order. These are for looking at a run; ``nurbs-cnc bag report`` computes the exact
figures from the toolpath itself.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from struct import error as struct_error

import numpy as np

from nurbs_cnc.bag import cdr, derived_messages
from nurbs_cnc.bag.qos import QosProfile
from nurbs_cnc.bag.writer import BagWriter, TopicInfo
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.io.urdf import chain_from_urdf

#: metres per joint_states length unit: the messages are SI (nurbs_cnc.bag.units), as TF and the URDF
JOINT_STATE_LENGTH_TO_M = 1.0
_DESCRIPTION, _JOINT_STATES = "robot_description", "joint_states"
_AXIS_REFERENCE, _TOOL_REFERENCE, _TOOL_STATE = "axis_reference", "tool_reference", "tool_state"
TRACKING_ERROR, TOOL_ERROR = "tracking_error", "tool_error"
TOOL_ERROR_NAMES = ("tracking", "contour", "feed", "reference_feed")
_NS = cdr.NANOSECONDS
# as tf2_ros offers them: /tf_static latched, /tf a plain stream
_STATIC_QOS = QosProfile(depth=1, reliability="reliable", durability="transient_local")
_STREAM_QOS = QosProfile(depth=100, reliability="reliable", durability="volatile")


class TfFromJointStates:
    """Call :meth:`derive` with every message written to ``writer`` (in log-time order); it
    writes the /tf and /tf_static messages that follow from it."""

    def __init__(self, writer: BagWriter, logger=None):
        self.writer = writer
        self.logger = logger
        self.chains: dict[str, tuple] = {}               # namespace -> ((joint, scale), ...), TfLayout
        self.written = 0
        self.without_description = 0
        self._disabled = False

    def derive(self, topic: str, data: bytes, log_time: int) -> None:
        namespace, _, name = topic.rpartition("/")
        if name == _DESCRIPTION:
            self._on_description(namespace, data, log_time)
        elif name == _JOINT_STATES and not self._disabled:
            chain = self.chains.get(namespace)
            if chain is None:
                self.without_description += 1
            else:
                self._on_joint_state(chain, data, log_time)

    def _ready(self) -> bool:
        """Register /tf and /tf_static, unless the graph publishes them itself."""
        if self._disabled:
            return False
        if self.writer.has_topic(derived_messages.TF_TOPIC) and not self.chains:
            self._disabled = True                        # recorded from the graph: keep it as it is
            self._warn("the graph publishes /tf; the recorder derives none")
            return False
        for name, qos in ((derived_messages.TF_TOPIC, _STREAM_QOS), (derived_messages.TF_STATIC_TOPIC, _STATIC_QOS)):
            if not self.writer.has_topic(name):
                self.writer.add_topic(TopicInfo(name=name, type=derived_messages.TF_TYPE, offered_qos_profiles=[qos],
                                                type_description_hash="", definition=derived_messages.tf_definition()))
        return True

    def _on_description(self, namespace: str, data: bytes, log_time: int) -> None:
        try:
            chain = chain_from_urdf(cdr.read_string(data))
        except (InputError, ValueError) as error:
            self._warn(f"{namespace}/{_DESCRIPTION}: {error}; no /tf from it")
            return
        if not self._ready():
            return
        movable = tuple((j, JOINT_STATE_LENGTH_TO_M if j.kind == "prismatic" else 1.0) for j in chain.movable)
        self.chains[namespace] = movable, {}
        static = [(j.parent, j.child, *j.transform()) for j in chain.fixed]
        if static:
            self._write(derived_messages.TF_STATIC_TOPIC, cdr.encode_tf_message(static, 0, 0), log_time)

    def _on_joint_state(self, chain, data: bytes, log_time: int) -> None:
        movable, layouts = chain
        stamp, names, position = _joint_state(data)
        positions = dict(zip(names, position))
        present = [(joint, scale) for joint, scale in movable if joint.name in positions]
        if not present:
            return
        key = tuple(joint.name for joint, _ in present)
        layout = layouts.get(key)
        if layout is None:
            layout = layouts[key] = cdr.TfLayout([(j.parent, j.child) for j, _ in present])
        poses = [joint.transform(positions[joint.name] * scale) for joint, scale in present]
        sec, nanosec = divmod(stamp, _NS)
        self._write(derived_messages.TF_TOPIC, layout.encode(sec, nanosec, poses), log_time)

    def _write(self, topic: str, data: bytes, log_time: int) -> None:
        self.writer.write(topic, data, log_time, log_time)
        self.written += 1

    def _warn(self, text: str) -> None:
        if self.logger is not None:
            self.logger.warning(text)


_last_joint_state: list = [None, None]


def _joint_state(data: bytes):
    """(stamp [ns], names, positions) of a joint state, decoded once per message for all that
    derive from it."""
    if _last_joint_state[0] is not data:
        msg = cdr.read_joint_state(data)
        _last_joint_state[:] = [data, (msg.stamp_ns, msg.names, msg.position)]
    return _last_joint_state[1]


class _Recent(OrderedDict):
    """stamp [ns] -> value, keeping the newest ``size``."""

    def __init__(self, size: int):
        super().__init__()
        self.size = size

    def put(self, key: int, value) -> None:
        self[key] = value
        if len(self) > self.size:
            self.popitem(last=False)


class _Tips:
    """The recent reference tool tips in arrival order, (capacity, 3) [m], found by stamp: the
    samples around one are a slice, not a dictionary walk."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.points = np.zeros((capacity, 3))
        self.count = 0
        self.slot = _Recent(capacity)                   # stamp -> arrival number

    def put(self, stamp: int, tip) -> None:
        self.points[self.count % self.capacity] = tip
        self.slot.put(stamp, self.count)
        self.count += 1

    def get(self, stamp: int):
        n = self.slot.get(stamp)
        return None if n is None else self.points[n % self.capacity]

    def around(self, stamp: int, window: int) -> np.ndarray:
        """The tips received within ``window`` of the one at ``stamp`` (those still held)."""
        n = self.slot[stamp]
        low, high = max(n - window, self.count - self.capacity, 0), min(n + window, self.count - 1)
        return self.points[np.arange(low, high + 1) % self.capacity]


class ErrorsFromStreams:
    """Writes ``NS/tracking_error`` and ``NS/tool_error`` (see the module docstring)."""

    def __init__(self, writer: BagWriter, window: int = 25, keep: int = 5000, every: int = 10):
        self.writer = writer
        self.every = int(every)
        self.seen: dict[str, int] = {}
        self.layouts: dict[tuple, cdr.JointStateLayout] = {}
        self.window = int(window)
        self.keep = keep
        self.axis_references: dict[str, _Recent] = {}
        self.tool_references: dict[str, _Tips] = {}
        self.last_tip: dict[str, tuple[int, tuple[float, ...]]] = {}
        self.written = 0

    def derive(self, topic: str, data: bytes, log_time: int) -> None:
        namespace, _, name = topic.rpartition("/")
        try:
            if name == _AXIS_REFERENCE:
                self._on_axis_reference(namespace, data)
            elif name == _JOINT_STATES:
                self._on_joint_state(namespace, data, log_time)
            elif name == _TOOL_REFERENCE:
                stamp, _, pose = cdr.read_pose_stamped(data)
                if namespace not in self.tool_references:
                    self.tool_references[namespace] = _Tips(self.keep)
                self.tool_references[namespace].put(stamp, pose[:3])
            elif name == _TOOL_STATE:
                self._on_tool_state(namespace, data, log_time)
        except (ValueError, struct_error):
            pass                                        # not the layout these are derived from

    def _recent(self, table: dict, namespace: str) -> _Recent:
        if namespace not in table:
            table[namespace] = _Recent(self.keep)
        return table[namespace]

    def _on_axis_reference(self, namespace: str, data: bytes) -> None:
        traj = cdr.read_trajectory(data)
        recent = self._recent(self.axis_references, namespace)
        for offset, positions in zip(traj.time_from_start_ns.tolist(), traj.positions.tolist()):
            recent.put(traj.stamp_ns + offset, (traj.names, positions))

    def _due(self, topic: str) -> bool:
        """Every ``every``-th sample of a stream: a plot needs no more, the recorder's CPU does."""
        n = self.seen.get(topic, 0)
        self.seen[topic] = n + 1
        return n % self.every == 0

    def _on_joint_state(self, namespace: str, data: bytes, log_time: int) -> None:
        if not self._due(namespace + _JOINT_STATES):
            return
        stamp, names, position = _joint_state(data)
        reference = self.axis_references.get(namespace, {}).get(stamp)
        if reference is None:
            return
        axes, wanted = reference
        measured = dict(zip(names, position))
        if not all(a in measured for a in axes):
            return
        error = [w - measured[a] for a, w in zip(axes, wanted)]
        self._write(f"{namespace}/{TRACKING_ERROR}", self._encode(stamp, axes, error), log_time)

    def _on_tool_state(self, namespace: str, data: bytes, log_time: int) -> None:
        stamp, _, pose = cdr.read_pose_stamped(data)
        tip = pose[:3]
        previous = self.last_tip.get(namespace)
        self.last_tip[namespace] = (stamp, tip)
        references = self.tool_references.get(namespace)
        if not self._due(namespace + _TOOL_STATE):
            return
        reference = None if references is None else references.get(stamp)
        if reference is None or previous is None or previous[0] >= stamp:
            return
        dt = (stamp - previous[0]) / _NS
        before = references.get(previous[0])
        values = (math.dist(tip, reference), self._contour(references.around(stamp, self.window), tip),
                  math.dist(tip, previous[1]) / dt, math.dist(reference, before) / dt if before is not None else 0.0)
        self._write(f"{namespace}/{TOOL_ERROR}", self._encode(stamp, TOOL_ERROR_NAMES, values), log_time)

    def _encode(self, stamp: int, names, values) -> bytes:
        layout = self.layouts.get(names)
        if layout is None:
            layout = self.layouts[names] = cdr.JointStateLayout(names, (len(names), 0, 0))
        return layout.encode(*divmod(stamp, _NS), values)

    @staticmethod
    def _contour(points: np.ndarray, tip) -> float:
        """Distance from ``tip`` to the polyline through ``points`` (n, 3)."""
        if len(points) < 2:
            return math.dist(tip, points[0])
        a, ab = points[:-1], np.diff(points, axis=0)
        length2 = np.einsum("ij,ij->i", ab, ab)
        s = np.clip(np.einsum("ij,ij->i", tip - a, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
        gap = a + s[:, None] * ab - tip
        return math.sqrt(float(np.einsum("ij,ij->i", gap, gap).min()))

    def _write(self, topic: str, data: bytes, log_time: int) -> None:
        if not self.writer.has_topic(topic):
            self.writer.add_topic(TopicInfo(name=topic, type="sensor_msgs/msg/JointState",
                                            offered_qos_profiles=[_STREAM_QOS]))
        self.writer.write(topic, data, log_time, log_time)
        self.written += 1


class DerivedTopics:
    """Everything derived, fed with each message as it is written (in log-time order)."""

    def __init__(self, writer: BagWriter, logger=None):
        self.parts = (TfFromJointStates(writer, logger), ErrorsFromStreams(writer))

    def derive(self, topic: str, data: bytes, log_time: int) -> None:
        for part in self.parts:
            part.derive(topic, data, log_time)
