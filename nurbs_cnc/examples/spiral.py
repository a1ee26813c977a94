"""The 5-axis spiral of thesis Sec. 4.7 (Eq. 4.96, Figs. 4.20-4.29) as CL data, and its fit settings.

Tool tip x = 15 cos u + 5 sin u, y = 15 sin u - 5 cos u, z = 15 u at 100 values of u spaced evenly
in [0, 4 pi] (two turns: the thesis' 273.860 mm, 84 mm/s and 4.19 s fit [0, 4 pi], not the printed
[0, 2 pi]; seed_cases.yaml). Tool axis from the rotary positions A = -acos(sin u / sqrt 5),
C = -atan(cos u / sqrt 5) through Eq. 4.32, O = [sin A sin C, sin A cos C, cos A].

Fit: the thesis' own setting - a cubic with 21 control points (Sec. 4.7), e_max = 0.02 mm, 1 mrad,
no chord tolerance (the chords of 100 points on two turns deviate from the helix by up to 0.06 mm,
so no faithful curve meets 0.005), gamma = 1, beta = 1e3, alpha = 0 (the helix' own jerk
|C_uuu| = 3.1e4 mm makes alpha = 1e-8 shrink it by more than e_max). Started at 21 control points
the fit holds its tolerances at once, on the knots of Eq. 3.35, and its arc-length table takes the
thesis' 16 feed-correction segments at eps_MSE = 1e-12 (0.007 % feed fluctuation at 84 mm/s).
Started at the 5 % rule (6) the tolerance loop ends at 25 control points whose inserted knots
leave the parameterization less even: 18 segments and 0.03 % at the same eps_MSE.
"""
from __future__ import annotations

import numpy as np

NAME = "spiral"
DESCRIPTION = ("5-axis spiral CL data (Eq. 4.96, Sec. 4.7): 100 points over u in [0, 4 pi], "
               "tool axes from A(u), C(u) (CSV)")

POINTS = 100
U_RANGE = (0.0, 4.0 * np.pi)
FIT = dict(degree=3, initial_control_points=21, gamma=1.0, beta=1.0e3, alpha=0.0, tol_position=0.02,
           tol_chord=None, tol_orientation=0.001)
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


def fit_options():
    from nurbs_cnc.core.fitting import FitOptions

    return FitOptions(**FIT)


def fit(progress=None):
    from nurbs_cnc.core.fitting import fit_toolpath

    return fit_toolpath(cl_data(), fit_options(), progress=progress)


def build() -> str:
    from nurbs_cnc.io.cl_files import format_csv

    return format_csv(cl_data(), header=DESCRIPTION + "\nx y z: tool tip [mm]; i j k: unit tool axis (Eq. 4.32)")
