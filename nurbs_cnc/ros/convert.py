"""Arrays <-> standard messages, in one place so every node (and the offline pipeline, which runs
the same conversions) maps them identically.

Conventions of the interface contract:
* every length on a message is in metres (REP 103), every array here in the machine's units
  (mm, rad): the conversion is :mod:`nurbs_cnc.bag.units`' (the per-sample nodes call it
  directly on their fixed CDR layouts);
* a tool pose is a ``geometry_msgs/Pose`` whose position is the tool tip [m] and whose
  orientation's z-axis is the unit tool axis (the minimal rotation taking z to the axis);
* a sample time t_k = k * Ts is carried in ``header.stamp``; :func:`step_index` inverts it
  (the integer-nanosecond arithmetic is :mod:`nurbs_cnc.bag.cdr`'s, which the nodes' raw
  messages use directly).
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration, Time
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from nurbs_cnc.bag import cdr, units
from nurbs_cnc.bag.cdr import NANOSECONDS
from nurbs_cnc.core.kinematics.quaternion import axis_from_quaternion, quaternion_from_axis


def stamp(t_ns: int) -> Time:
    """``builtin_interfaces/Time`` for a time in integer nanoseconds."""
    return Time(sec=t_ns // NANOSECONDS, nanosec=t_ns % NANOSECONDS)


def stamp_ns(time_msg) -> int:
    return time_msg.sec * NANOSECONDS + time_msg.nanosec


def sample_time_ns(k: int, sample_time_ns: int) -> int:
    return k * sample_time_ns


def step_index(time_msg, sample_time_ns: int) -> int:
    """The sample index k of a stamp t_k = k Ts (exact: stamps are integer nanoseconds);
    InputError (a ValueError) for a stamp between two samples."""
    return cdr.step_index(stamp_ns(time_msg), sample_time_ns)


def set_pose(pose, position, axis) -> None:
    """Fill a ``geometry_msgs/Pose`` from a tool-tip position [mm] and a unit tool axis."""
    pose.position.x, pose.position.y, pose.position.z = (units.to_si(float(v)) for v in position)
    q = quaternion_from_axis(float(axis[0]), float(axis[1]), float(axis[2]))
    o = pose.orientation
    o.x, o.y, o.z, o.w = q


def pose_arrays(pose) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position [mm], unit tool axis) of a ``geometry_msgs/Pose``."""
    p, o = pose.position, pose.orientation
    return tuple(units.from_si(v) for v in (p.x, p.y, p.z)), axis_from_quaternion(o.x, o.y, o.z, o.w)


def trajectory_message(names, k0_ns: int, ts_ns: int, position, velocity, acceleration,
                       frame_id: str = "") -> JointTrajectory:
    """A block of (n, m) axis arrays as a JointTrajectory message object, point i at
    time_from_start = i ``ts_ns`` (what :class:`nurbs_cnc.bag.cdr.JointTrajectoryLayout` writes)."""
    msg = JointTrajectory(joint_names=list(names))
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k0_ns, NANOSECONDS)
    rows = zip(np.asarray(position).tolist(), np.asarray(velocity).tolist(), np.asarray(acceleration).tolist())
    for i, (q, v, a) in enumerate(rows):
        sec, nanosec = cdr.step_stamp(i, ts_ns)
        msg.points.append(JointTrajectoryPoint(positions=q, velocities=v, accelerations=a,
                                               time_from_start=Duration(sec=sec, nanosec=nanosec)))
    return msg
