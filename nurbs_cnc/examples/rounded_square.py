"""A closed rounded square with a tilting tool axis (stand-in for the thesis' Toolpath 2, Sec. 3.4.4).

The thesis does not give Toolpath 2's geometry (613 points, closed, starting and ending at the
bottom centre, denser on the left and right sides, a consistently changing orientation). This
one is the superellipse |x|^4 + |y|^4 = a^4, a = 50 mm (a square with curvature-continuous
rounded corners) in the plane z = 0, traversed counter-clockwise from (0, -a); points are spaced
twice as densely where the path runs vertically (left and right sides) as where it runs
horizontally. The tool leans 15 degrees outwards from +z in the direction of the outward normal,
so the tool axis turns once around z along the path.

With the thesis' method (``FitOptions.thesis()``) it needs alpha = 1e-10: with alpha = 1e-8 the
jerk term of Eq. 3.66 as printed biases the corners of a 350 mm closed path by more than e_max (it
grows with the length^5). The default, scale-free weights need no such choice (``rounded_square_fit``).
"""
from __future__ import annotations

import numpy as np

NAME = "rounded_square"
DESCRIPTION = "Closed rounded square (superellipse n = 4, 100 x 100 mm), 613 points, tool tilted 15 deg outwards (CSV)"

A = 50.0
EXPONENT = 4.0
POINTS = 613
TILT = np.radians(15.0)
DENSITY_SIDES = 2.0


def _curve(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    e = 2.0 / EXPONENT
    return A * np.column_stack([np.sign(c) * np.abs(c) ** e, np.sign(s) * np.abs(s) ** e])


def cl_data(points: int = POINTS):
    from nurbs_cnc.io.cl_files import CLData

    # Place the points by a weighted arc length: weight DENSITY_SIDES where the path runs vertically.
    t = np.linspace(-0.5 * np.pi, 1.5 * np.pi, 40001)
    P = _curve(t)
    step = np.diff(P, axis=0)
    ds = np.linalg.norm(step, axis=1)
    weight = 1.0 + (DENSITY_SIDES - 1.0) * (step[:, 1] / ds) ** 2
    m = np.concatenate(([0.0], np.cumsum(ds * weight)))
    tk = np.interp(np.linspace(0.0, m[-1], points), m, t)
    xy = _curve(tk)
    xy[-1] = xy[0]
    # Outward normal: the gradient of |x|^n + |y|^n.
    n = EXPONENT
    g = np.sign(xy) * np.abs(xy) ** (n - 1)
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    axes = np.column_stack([np.sin(TILT) * g, np.full(points, np.cos(TILT))])
    axes[-1] = axes[0]
    q = np.column_stack([xy, np.zeros(points)])
    return CLData(positions=q, tool_axes=axes, source_id=NAME)


def build() -> str:
    from nurbs_cnc.io.cl_files import format_csv

    return format_csv(cl_data(), header=DESCRIPTION + "\nx y z: tool tip [mm]; i j k: unit tool axis")
