"""The recorder's own TFMessage: its CDR bytes (nurbs_cnc.bag.cdr) equal the rosbags serializer's,
and its schema text is one rosbags parses into the ROS 2 Jazzy type."""
from __future__ import annotations

import numpy as np

from nurbs_cnc.bag import cdr
from nurbs_cnc.bag import derived_messages as messages_cdr


def test_the_cdr_bytes_are_those_of_an_independent_serializer(typestore):
    rng = np.random.default_rng(0)
    transforms = []
    for i in range(4):
        q = rng.normal(size=4)
        transforms.append((f"frame_{i}", "c" * i, rng.normal(size=3).tolist(), (q / np.linalg.norm(q)).tolist()))
    data = cdr.encode_tf_message(transforms, 12, 345)
    msg = typestore.deserialize_cdr(data, messages_cdr.TF_TYPE)
    assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [(p, c) for p, c, _, _ in transforms]
    assert all((t.header.stamp.sec, t.header.stamp.nanosec) == (12, 345) for t in msg.transforms)
    assert bytes(typestore.serialize_cdr(msg, messages_cdr.TF_TYPE)) == data
    empty = cdr.encode_tf_message([], 0, 0)
    again = typestore.serialize_cdr(typestore.deserialize_cdr(empty, messages_cdr.TF_TYPE), messages_cdr.TF_TYPE)
    assert bytes(again) == empty


def test_the_schema_text_is_the_ros2msg_layout_of_tfmessage():
    from rosbags.typesys import get_types_from_msg

    definition = messages_cdr.tf_definition()
    assert definition.text.startswith("geometry_msgs/TransformStamped[] transforms\n")
    parts = definition.text.split("\n" + "=" * 80 + "\n")
    names = [part.split("\n", 1)[0] for part in parts[1:]]
    assert names[0] == "MSG: geometry_msgs/TransformStamped"
    assert {"MSG: geometry_msgs/Transform", "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"} <= set(names)
    types = get_types_from_msg(parts[0], messages_cdr.TF_TYPE)
    assert messages_cdr.TF_TYPE in types


def test_a_joint_state_is_exactly_the_independent_serializers(typestore):
    data = cdr.JointStateLayout(("x", "yy", "c"), (3, 0, 0)).encode(7, 8, (0.5, -1.25, 3.0))
    msg = typestore.deserialize_cdr(data, "sensor_msgs/msg/JointState")
    assert list(msg.name) == ["x", "yy", "c"] and msg.position.tolist() == [0.5, -1.25, 3.0]
    assert msg.velocity.size == msg.effort.size == 0 and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 8)
    assert bytes(typestore.serialize_cdr(msg, "sensor_msgs/msg/JointState")) == data
