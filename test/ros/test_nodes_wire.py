"""Fixed-layout CDR of the lockstep messages against rclpy's and rosbags' (de)serializers."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from nurbs_cnc.ros.nodes.wire import JointStateLayout

AXES = ["x", "y", "z", "a", "c"]


def test_encoded_joint_state_is_plain_cdr():
    layout = JointStateLayout(AXES)
    raw = layout.encode(12, 345_000_000, [1.5, -2.0, 3e-9, 0.25, -7.0], [0.1] * 5, [9.0, -10.0, 0.0, 1e-300, 4.0])
    msg = deserialize_message(raw, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_000_000)
    assert list(msg.name) == AXES and list(msg.effort) == [9.0, -10.0, 0.0, 1e-300, 4.0]
    store = get_typestore(Stores.ROS2_JAZZY)                     # an independent CDR reader (strict size)
    other = store.deserialize_cdr(raw, "sensor_msgs/msg/JointState")
    assert np.array_equal(other.position, [1.5, -2.0, 3e-9, 0.25, -7.0]) and other.name == AXES


def test_decoding_matches_rclpy_serialized_messages_and_rejects_others():
    layout = JointStateLayout(AXES)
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
    layouts = {a: JointStateLayout([a], (0, 0, 1)) for a in AXES}
    raw = layouts[axis].encode(1, 2, effort=(-3.25,))
    assert [a for a, layout in layouts.items() if layout.matches(raw)] == [axis]
    assert layouts[axis].values(raw, 2) == (-3.25,)
    assert list(deserialize_message(raw, JointState).name) == [axis]


def test_pose_layout_round_trips_through_rclpy_and_rosbags():
    from geometry_msgs.msg import PoseStamped

    from nurbs_cnc.ros.nodes.wire import PoseStampedLayout

    layout = PoseStampedLayout("workpiece")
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
