"""The 5-axis spiral of thesis Sec. 4.7 (Eq. 4.96, Figs. 4.20-4.29) as CL data.

Tool tip x = 15 cos u + 5 sin u, y = 15 sin u - 5 cos u, z = 15 u at 100 values of u spaced evenly
in [0, 4 pi] (two turns: the thesis' 273.860 mm, 84 mm/s and 4.19 s fit [0, 4 pi], not the printed
[0, 2 pi]; seed_cases.yaml). Tool axis from the rotary positions A = -acos(sin u / sqrt 5),
C = -atan(cos u / sqrt 5) through Eq. 4.32, O = [sin A sin C, sin A cos C, cos A].

The default options fit it as they fit any CL file (``spiral_fit``); the thesis' own cubic with 21
control points is the committed ``spiral_toolpath`` (see spiral_toolpath.py for its settings).
"""
from __future__ import annotations

import numpy as np

NAME = "spiral"
DESCRIPTION = ("5-axis spiral CL data (Eq. 4.96, Sec. 4.7): 100 points over u in [0, 4 pi], "
               "tool axes from A(u), C(u) (CSV)")

POINTS = 100
U_RANGE = (0.0, 4.0 * np.pi)
ANALYTIC_LENGTH = float(np.sqrt(475.0) * 4.0 * np.pi)  # |C'(u)| = sqrt(15^2 + 5^2 + 15^2)


def tool_tip(u):
    u = np.asarray(u, dtype=float)
    return np.stack([15 * np.cos(u) + 5 * np.sin(u), 15 * np.sin(u) - 5 * np.cos(u), 15 * u], axis=-1)


def rotary(u):
    """A(u), C(u) [rad] of Eq. 4.96."""
    u = np.asarray(u, dtype=float)
    return -np.arccos(np.sin(u) / np.sqrt(5.0)), -np.arctan(np.cos(u) / np.sqrt(5.0))


def cl_data(points: int = POINTS):
    from nurbs_cnc.core.kinematics import orientation_from_rotary
    from nurbs_cnc.io.cl_files import CLData

    u = np.linspace(*U_RANGE, points)
    return CLData(positions=tool_tip(u), tool_axes=orientation_from_rotary(*rotary(u)), source_id=NAME)


def build() -> str:
    from nurbs_cnc.io.cl_files import format_csv

    return format_csv(cl_data(), header=DESCRIPTION + "\nx y z: tool tip [mm]; i j k: unit tool axis (Eq. 4.32)")
