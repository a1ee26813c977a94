"""Fixed-layout CDR of the lockstep messages (nurbs_cnc.bag.cdr) against rclpy's and rosbags'
(de)serializers; every layout here also passes the nodes' one-time check against rclpy."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from nurbs_cnc.bag.cdr import (
    EffortLayouts,
    JointStateLayout,
    JointTrajectoryLayout,
    PoseStampedLayout,
    TfLayout,
    TrajectoryDecoder,
)
from nurbs_cnc.ros.bag_bridge import check_layout
from nurbs_cnc.ros.convert import trajectory_message

AXES = ["x", "y", "z", "a", "c"]


def test_encoded_joint_state_is_plain_cdr():
    layout = check_layout(JointStateLayout(AXES))
    raw = layout.encode(12, 345_000_000, [1.5, -2.0, 3e-9, 0.25, -7.0], [0.1] * 5, [9.0, -10.0, 0.0, 1e-300, 4.0])
    msg = deserialize_message(raw, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_000_000)
    assert list(msg.name) == AXES and list(msg.effort) == [9.0, -10.0, 0.0, 1e-300, 4.0]
    store = get_typestore(Stores.ROS2_JAZZY)                     # an independent CDR reader (strict size)
    other = store.deserialize_cdr(raw, "sensor_msgs/msg/JointState")
    assert np.array_equal(other.position, [1.5, -2.0, 3e-9, 0.25, -7.0]) and other.name == AXES


def test_decoding_matches_rclpy_serialized_messages_and_rejects_others():
    layout = check_layout(JointStateLayout(AXES))
    msg = JointState(name=AXES, position=[1.0, 2.0, 3.0, 4.0, 5.0], velocity=[6.0] * 5, effort=[0.5] * 5)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 7
    raw = serialize_message(msg)[:len(layout.template)]
    assert layout.matches(raw)
    assert layout.stamp(raw) == (3, 7) and layout.values(raw, 0) == (1.0, 2.0, 3.0, 4.0, 5.0)
    renamed = serialize_message(JointState(name=["x", "y", "z", "a", "b"], position=[0.0] * 5, velocity=[0.0] * 5,
                                           effort=[0.0] * 5))[:len(layout.template)]
    assert not layout.matches(renamed)


@pytest.mark.parametrize("axis", AXES)
def test_effort_layouts_identify_their_axis(axis):
    layouts = {a: check_layout(JointStateLayout([a], (0, 0, 1))) for a in AXES}
    raw = layouts[axis].encode(1, 2, effort=(-3.25,))
    assert [a for a, layout in layouts.items() if layout.matches(raw)] == [axis]
    assert layouts[axis].values(raw, 2) == (-3.25,)
    assert list(deserialize_message(raw, JointState).name) == [axis]


def test_pose_layout_round_trips_through_rclpy_and_rosbags():
    from geometry_msgs.msg import PoseStamped

    layout = check_layout(PoseStampedLayout("workpiece"))
    pose = (1.25, -2.5, 188.49555921538757, 0.1, -0.2, 0.0, 0.9746794344808963)
    raw = layout.encode(4, 999_000_000, pose)
    msg = deserialize_message(raw, PoseStamped)
    assert msg.header.frame_id == "workpiece" and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (4, 999_000_000)
    assert (msg.pose.position.z, msg.pose.orientation.w) == (pose[2], pose[6])
    other = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, "geometry_msgs/msg/PoseStamped")
    assert other.pose.orientation.x == 0.1
    plain = serialize_message(msg)
    assert layout.matches(plain) and layout.pose(plain) == pose and layout.stamp(plain) == (4, 999_000_000)
    msg.header.frame_id = "map"
    assert not layout.matches(serialize_message(msg))


@pytest.mark.parametrize("n", [1, 99, 100])
def test_trajectory_layout_is_plain_cdr_for_rclpy_and_rosbags(n):
    from trajectory_msgs.msg import JointTrajectory

    rng = np.random.default_rng(n)
    q, v, a = (rng.normal(size=(n, 5)) * 10.0 ** rng.integers(-300, 300, size=(n, 5)) for _ in range(3))
    layout = check_layout(JointTrajectoryLayout(AXES, n, 1_000_000))
    raw = layout.encode(2, 3_000_000, q, v, a)
    msg = deserialize_message(raw, JointTrajectory)
    assert list(msg.joint_names) == AXES and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (2, 3_000_000)
    assert np.array_equal([p.positions for p in msg.points], q)
    assert np.array_equal([p.accelerations for p in msg.points], a)
    assert [p.time_from_start.nanosec for p in msg.points] == [i * 1_000_000 for i in range(n)]
    other = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, "trajectory_msgs/msg/JointTrajectory")
    assert np.array_equal(np.array([p.velocities for p in other.points]), v)
    plain = serialize_message(trajectory_message(AXES, 2_003_000_000, 1_000_000, q, v, a))[:len(layout.template)]
    assert layout.matches(plain) and all(np.array_equal(x, y) for x, y in zip(layout.decode(plain), (q, v, a)))


def test_trajectory_layout_rejects_other_shapes_and_time_bases():
    q = np.arange(20.0).reshape(4, 5)
    layout = check_layout(JointTrajectoryLayout(AXES, 4, 1_000_000))
    for msg in (trajectory_message(AXES, 0, 2_000_000, q, q, q),               # another Ts
                trajectory_message(["x", "y", "z", "a", "b"], 0, 1_000_000, q, q, q)):
        assert not layout.matches(serialize_message(msg)[:len(layout.template)])
    checked = []
    decoder = TrajectoryDecoder(1_000_000, check=lambda layout: checked.append(check_layout(layout)))
    # as a subscription delivers it: the CDR bytes without serialize_message's spare capacity
    raw = serialize_message(trajectory_message(AXES, 5_000_000, 1_000_000, q, q + 1, q + 2))[:len(layout.template)]
    for _ in range(2):                                    # learnt on the first, fixed layout on the second
        stamp, names, *arrays = decoder.decode(raw)
        assert stamp == 5_000_000 and list(names) == AXES
        assert all(np.array_equal(x, q + i) for i, x in enumerate(arrays))
    assert len(decoder._layouts) == 1 and len(checked) == 1


def test_effort_lookup_finds_the_axis_or_nothing():
    layouts = EffortLayouts(AXES, check=check_layout)
    for axis in AXES:
        hit = layouts.lookup(layouts.layouts[axis].encode(0, 0, effort=(1.0,)))
        assert hit is not None and hit[0] == axis
    foreign = serialize_message(JointState(name=["b"], effort=[1.0]))
    assert layouts.lookup(foreign[:len(layouts.layouts["x"].template)]) is None
    assert layouts.lookup(serialize_message(JointState(name=["x", "y"], effort=[1.0, 2.0]))) is None


@pytest.mark.parametrize("make", ["joint_states", "effort", "velocity_only", "positions_only", "pose", "pose_unframed",
                                  "trajectory", "tf"])
def test_encoded_messages_are_the_canonical_cdr_with_zeroed_padding(make):
    """What the graph publishes is byte for byte what an independent serializer (rosbags, which
    zeroes padding) writes for the same message: no stale heap bytes reach the wire or the bags."""
    rng = np.random.default_rng(7)
    raw, type_name = {
        "joint_states": lambda: (JointStateLayout(AXES).encode(3, 4, *rng.normal(size=(3, 5))),
                                 "sensor_msgs/msg/JointState"),
        "effort": lambda: (JointStateLayout(["c"], (0, 0, 1)).encode(1, 2, effort=(0.5,)), "sensor_msgs/msg/JointState"),
        "velocity_only": lambda: (JointStateLayout(["x", "yy", "zzz"], (0, 3, 1)).encode(1, 2, velocity=(1, 2, 3),
                                                                                    effort=(4,)),
                                  "sensor_msgs/msg/JointState"),
        "positions_only": lambda: (JointStateLayout(["x", "yy", "c"], (3, 0, 0)).encode(1, 2, (0.5, -1.0, 2.0)),
                                   "sensor_msgs/msg/JointState"),
        "pose": lambda: (PoseStampedLayout("workpiece").encode(5, 6, rng.normal(size=7)), "geometry_msgs/msg/PoseStamped"),
        "tf": lambda: (TfLayout([("world", "x"), ("x", "c_link")]).encode(
            1, 2, [(rng.normal(size=3), (0.0, 0.0, 0.6, 0.8)), (rng.normal(size=3), (0.0, 0.0, 0.0, 1.0))]),
            "tf2_msgs/msg/TFMessage"),
        "pose_unframed": lambda: (PoseStampedLayout("").encode(5, 6, rng.normal(size=7)), "geometry_msgs/msg/PoseStamped"),
        "trajectory": lambda: (JointTrajectoryLayout(["x", "yy", "c"], 3, 1_000_000, "w").encode(
            1, 2, *rng.normal(size=(3, 3, 3))), "trajectory_msgs/msg/JointTrajectory"),
    }[make]()
    store = get_typestore(Stores.ROS2_JAZZY)
    assert bytes(store.serialize_cdr(store.deserialize_cdr(raw, type_name), type_name)) == raw



@pytest.mark.parametrize("make", [lambda: JointStateLayout(["abcd"], (1, 1, 1)), lambda: PoseStampedLayout("abcd"),
                                  lambda: JointTrajectoryLayout(["abcd"], 2, 1_000_000)])
def test_the_rclpy_check_refuses_a_layout_built_by_a_wrong_rule(make, monkeypatch):
    """check_layout is no formality: the same layouts built with float64 aligned to 4 bytes
    instead of 8 (after these names the two rules part) are refused (the trajectory's own
    alignment check refuses it first)."""
    from nurbs_cnc.bag import cdr

    check_layout(make())
    align = cdr.CdrWriter.align
    monkeypatch.setattr(cdr.CdrWriter, "align", lambda self, size: align(self, min(size, 4)))
    with pytest.raises(RuntimeError, match="disagrees with rclpy's serializer|off their 8-byte alignment"):
        check_layout(make())
