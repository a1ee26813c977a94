"""Tool axis <-> unit quaternion, the form a tool orientation takes in a ``geometry_msgs/Pose``.

The quaternion of a tool axis ``a`` is the minimal rotation taking +z to ``a`` (no twist about
the tool axis, which a spinning tool does not have). Pure floats: the interpolator node converts
one sample per tick, and the offline pipeline runs the very same conversion, so both feed the
inverse kinematics the same bits.
"""
from __future__ import annotations

import math


def quaternion_from_axis(ax: float, ay: float, az: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the minimal rotation taking +z to the unit vector (ax, ay, az)."""
    horizontal = ax * ax + ay * ay
    # q ~ (z x a, 1 + z.a); near a = -z, 1 + az cancels: use (1 + az) = (ax^2 + ay^2) / (1 - az)
    w = 1.0 + az if az >= 0.0 else horizontal / (1.0 - az)
    if horizontal == 0.0 and w == 0.0:  # exactly -z: a half turn about x
        return (1.0, 0.0, 0.0, 0.0)
    norm = math.sqrt(horizontal + w * w)
    return (-ay / norm, ax / norm, 0.0, w / norm)


def axis_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """The z-axis of the rotation (x, y, z, w): the third column of its matrix."""
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))
