"""The batch CDR decoder against rclpy's deserialization, message by message."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from nurbs_cnc.analysis.cdr import decode_joint_states, decode_poses


def pose(k: int, frame: str, rng) -> bytes:
    m = PoseStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = k // 1000, (k % 1000) * 1_000_000
    m.header.frame_id = frame
    p, o = m.pose.position, m.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = (float(v) for v in rng.normal(size=7))
    return serialize_message(m)


def joint_state(k: int, names, counts, rng, frame="machine") -> bytes:
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = k, 17 * k
    m.header.frame_id = frame
    m.name = list(names)
    m.position, m.velocity, m.effort = ([float(v) for v in rng.normal(size=c)] for c in counts)
    return serialize_message(m)


def test_poses_equal_rclpy_for_mixed_frame_ids_and_a_foreign_encoding():
    rng = np.random.default_rng(1)
    frames = ["workpiece", "w", "", "machine_table_frame"]
    data = [pose(k, frames[k % 4], rng) for k in range(200)]
    data[7] = b"\x00\x00" + data[7][2:]                  # big-endian header: not for the fast path
    data[11] = data[11][:20]                             # truncated: not for the fast path either
    batch = decode_poses(data)
    assert batch.fallback == (7, 11)
    assert batch.index.tolist() == [i for i in range(200) if i not in (7, 11)]
    for row, i in enumerate(batch.index):
        m = deserialize_message(data[i], PoseStamped)
        p, o = m.pose.position, m.pose.orientation
        assert batch.values[row].tolist() == [p.x, p.y, p.z, o.x, o.y, o.z, o.w]
        assert batch.stamp_ns[row] == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec


def test_joint_states_equal_rclpy_per_name_set_and_array_lengths():
    rng = np.random.default_rng(2)
    data = []
    for k in range(300):
        if k % 3 == 0:
            data.append(joint_state(k, ["x", "y", "z", "a", "c"], (5, 5, 5), rng))
        else:                                            # one effort message per axis, equal lengths
            data.append(joint_state(k, ["x" if k % 3 == 1 else "y"], (0, 0, 1), rng))
    data.append(joint_state(300, ["x", "y"], (2, 0, 2), rng))          # another layout
    batch = decode_joint_states(data)
    # the most common array lengths take the fast path; the rest is left to rclpy
    assert batch.counts == (0, 0, 1)
    assert set(batch.fallback) == {k for k in range(300) if k % 3 == 0} | {300}
    for row, i in enumerate(batch.index):
        m = deserialize_message(data[i], JointState)
        assert batch.names[row] == tuple(m.name)
        assert batch.field(2)[row].tolist() == list(m.effort) and batch.field(0)[row].size == 0
        assert batch.stamp_ns[row] == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
    full = decode_joint_states([d for k, d in enumerate(data[:300]) if k % 3 == 0])
    assert full.counts == (5, 5, 5) and full.fallback == ()
    for row, i in enumerate(full.index):
        m = deserialize_message(data[3 * i], JointState)
        assert [full.field(j)[row].tolist() for j in range(3)] == [list(m.position), list(m.velocity), list(m.effort)]


def test_rosbags_serialization_decodes_the_same(typestore):
    rng = np.random.default_rng(3)
    T = typestore.types
    values = rng.normal(size=(20, 3))
    data = [bytes(typestore.serialize_cdr(T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=5), frame_id="m"),
        name=["x", "y", "z"], position=values[k], velocity=-values[k], effort=np.zeros(0)),
        "sensor_msgs/msg/JointState")) for k in range(20)]
    batch = decode_joint_states(data)
    assert batch.fallback == () and batch.counts == (3, 3, 0)
    np.testing.assert_array_equal(batch.field(0), values)
    np.testing.assert_array_equal(batch.field(1), -values)
    assert batch.stamp_ns.tolist() == [k * 10**9 + 5 for k in range(20)]


def test_trajectories_equal_rclpy():
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from nurbs_cnc.analysis.cdr import decode_trajectory

    rng = np.random.default_rng(4)
    for n_points, frame in ((50, "machine"), (1, ""), (7, "m")):
        m = JointTrajectory()
        m.header.stamp.sec, m.header.stamp.nanosec = 3, 250_000_000
        m.header.frame_id = frame
        m.joint_names = ["x", "y", "z", "a", "c"]
        for i in range(n_points):
            p = JointTrajectoryPoint()
            p.positions, p.velocities, p.accelerations = ([float(v) for v in rng.normal(size=5)] for _ in range(3))
            p.time_from_start.sec, p.time_from_start.nanosec = 0, i * 1_000_000
            m.points.append(p)
        data = serialize_message(m)
        traj = decode_trajectory(data)
        back = deserialize_message(data, JointTrajectory)
        assert traj.stamp_ns == 3_250_000_000 and traj.names == tuple(back.joint_names)
        for field in ("positions", "velocities", "accelerations"):
            np.testing.assert_array_equal(getattr(traj, field), [list(getattr(p, field)) for p in back.points])
        assert traj.time_from_start_ns.tolist() == [i * 1_000_000 for i in range(n_points)]
    for cut in (10, 30, 60, len(data) // 2):
        with pytest.raises(ValueError):
            decode_trajectory(data[:cut])
