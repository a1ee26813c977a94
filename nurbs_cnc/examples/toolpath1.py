"""Toolpath 1 of the thesis (Sec. 3.4.4, Eq. 3.69-3.70, Figs. 3.16-3.20), on the substitute surface.

The printed Eq. 3.69 makes z = r + 30, so the strip at constant v is a straight line with a
constant normal; seed_cases.yaml substitutes ``z = 60u^3 - 90u^2 + 50`` (r as printed). The CC
points are the strip v = -0.98 pi at 300 values of u spaced evenly in [0, 1.5] ("natural spacing
in u"); the tool axis is the unit surface normal dS/du x dS/dv (Eq. 3.70), pointing up (+z).
The thesis' fit of it (gamma = 1, alpha = 1e-8, beta = 1e3, e_max = 0.02 mm, chord-error sum
0.005, orientation 1 mrad, cubic: ``FitOptions.thesis()``) is the committed ``toolpath1_toolpath``;
``toolpath1_fit`` is the default fit.
"""
from __future__ import annotations

import numpy as np

NAME = "toolpath1"
DESCRIPTION = ("Toolpath 1 CL data (Sec. 3.4.4): ruled-surface strip v = -0.98 pi of the substitute of Eq. 3.69, "
               "300 points with surface normals (CSV)")

POINTS = 300
U_RANGE = (0.0, 1.5)
STRIP_V = -0.98 * np.pi


def surface_point(u, v):
    """S(u, v) of the substitute surface, (N, 3) mm."""
    u = np.asarray(u, dtype=float)
    r = 60 * u**3 - 90 * u**2 + 90 * u + 20
    z = 60 * u**3 - 90 * u**2 + 50
    return np.stack([r * np.cos(v), r * np.sin(v), z], axis=-1)


def surface_normal(u, v):
    """Unit n = dS/du x dS/dv / |...|, (N, 3); = r [-z' cos v, -z' sin v, r'] before normalizing."""
    u = np.asarray(u, dtype=float)
    r = 60 * u**3 - 90 * u**2 + 90 * u + 20
    dr = 180 * u**2 - 180 * u + 90
    dz = 180 * u**2 - 180 * u
    Su = np.stack([dr * np.cos(v), dr * np.sin(v), dz], axis=-1)
    Sv = np.stack([-r * np.sin(v), r * np.cos(v), np.zeros_like(u)], axis=-1)
    n = np.cross(Su, Sv)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def cl_data(points: int = POINTS):
    """The CL data as a CLData (positions mm, unit tool axes)."""
    from nurbs_cnc.io.cl_files import CLData

    u = np.linspace(*U_RANGE, points)
    return CLData(positions=surface_point(u, STRIP_V), tool_axes=surface_normal(u, STRIP_V), source_id=NAME)


def build() -> str:
    from nurbs_cnc.io.cl_files import format_csv

    return format_csv(cl_data(), header=DESCRIPTION + "\nx y z: tool tip [mm]; i j k: unit surface normal")
