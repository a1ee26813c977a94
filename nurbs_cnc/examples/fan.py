"""A fan-shaped X-Y toolpath with four sharp turns (stand-in for the thesis' unpublished 89-point fan).

The thesis' fan (Sec. 3.4.4, 4.7: 89 points, 125 x 125 mm, fitted to a quintic of 55 control
points and 602.075 mm) is not listed, so this module builds one of the same kind: a sector of
radius R = 128.6 mm opening to +x from a pivot at (0, R/2), traced as

    lower edge (pivot -> lower tip, slightly bowed) | turn 1 | outer arc to -3 deg | turn 2 |
    inward hook crossing the fan's axis at r = 0.12 R, then the mirror image: turn 3, arc, turn 4,
    upper edge back towards the pivot.

Points gather towards the four turns and the axis crossing (sine / cosine spacing per piece): 45
points per half, the middle one shared, 89 in all, z = 0. The first half (points 0..44) scaled to 370 mm wide is the
45-point, 370 x 185 mm path of the thesis' fit study (``fan_half``).

Fit: quintic, e_max = 0.02 mm (no chord or orientation tolerance: the arc's chords deviate from
it by up to 0.07 mm), gamma = 1, beta = 1e3, alpha = 1e-16. The thesis' alpha = 1e-8 cannot hold
turns this sharp: with u in [0, 1], int |C_uuu|^2 du at a turn of radius rho on a 600 mm path grows
like L^5 / rho^3, and alpha = 1e-8 rounds the turns to a radius of ~10-20 mm (errors of ~1.5 mm
with all 89 control points); 1e-16 keeps them at radii of 0.04-0.2 mm (curvature peaks of
about 6-25 1/mm).
"""
from __future__ import annotations

import numpy as np

NAME = "fan"
DESCRIPTION = "Fan-shaped X-Y CL data: 89 points, ~129 x 129 mm, four sharp turns, ~602 mm (CSV, z = 0)"

R = 128.6            # sector radius, mm
HALF_ANGLE = np.radians(30.0)
ARC_END = np.radians(-3.0)
POINTS_PER_PIECE = (14, 12, 18)   # intervals on edge, arc, hook of one half
FIT = dict(degree=5, gamma=1.0, beta=1.0e3, alpha=1.0e-16, tol_position=0.02, tol_chord=None)
HALF_WIDTH = 370.0   # mm, the fit study's size (Sec. 3.4.4)


def _bezier(P: np.ndarray, t: np.ndarray) -> np.ndarray:
    t = t[:, None]
    return (1 - t) ** 3 * P[0] + 3 * (1 - t) ** 2 * t * P[1] + 3 * (1 - t) * t**2 * P[2] + t**3 * P[3]


def _half() -> np.ndarray:
    """Points 0..44 relative to the pivot, (45, 2)."""
    n_edge, n_arc, n_hook = POINTS_PER_PIECE
    r0, bow = 0.024 * R, np.radians(3.0)
    a1, a2 = -HALF_ANGLE, ARC_END
    s = np.sin(0.5 * np.pi * np.arange(n_edge) / n_edge)  # dense towards turn 1
    r = r0 + (R - r0) * s
    th = a1 + bow * np.sin(np.pi * (r - r0) / (R - r0))
    edge = np.column_stack([r * np.cos(th), r * np.sin(th)])
    s = 0.5 * (1 - np.cos(np.pi * np.arange(n_arc) / n_arc))  # dense at turns 1 and 2
    th = a1 + (a2 - a1) * s
    arc = R * np.column_stack([np.cos(th), np.sin(th)])
    s = 0.5 * (1 - np.cos(np.pi * np.arange(n_hook + 1) / n_hook))  # dense after turn 2 and at the axis
    start = R * np.array([np.cos(a2), np.sin(a2)])
    end = np.array([0.12 * R, 0.0])  # crosses the fan's axis upwards
    hook = _bezier(np.array([start, start - 0.48 * start, end - [0.0, 0.064 * R], end]), s)
    return np.vstack([edge, arc, hook])


def positions() -> np.ndarray:
    """The 89 CC points, (89, 3) mm."""
    half = _half()
    full = np.vstack([half, (half[:-1] * [1.0, -1.0])[::-1]]) + [0.0, 0.5 * R]
    return np.column_stack([full, np.zeros(full.shape[0])])


def half_positions() -> np.ndarray:
    """The fit study's 45 points: the first half scaled to 370 mm wide, (45, 3) mm."""
    q = positions()[:45]
    q = q - [q[:, 0].min(), 0.0, 0.0]
    return q * (HALF_WIDTH / np.ptp(q[:, 0]))


def cl_data():
    from nurbs_cnc.io.cl_files import CLData

    return CLData(positions=positions(), source_id=NAME)


def fit_options():
    from nurbs_cnc.core.fitting import FitOptions

    return FitOptions(**FIT)


def fit(progress=None):
    from nurbs_cnc.core.fitting import fit_toolpath

    return fit_toolpath(cl_data(), fit_options(), progress=progress)


def build() -> str:
    from nurbs_cnc.io.cl_files import format_csv

    return format_csv(cl_data(), header=DESCRIPTION + "\nx y z: tool tip [mm]")
