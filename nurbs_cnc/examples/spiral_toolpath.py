"""The spiral fitted as in the thesis: the cubic, 21-control-point double spline of Sec. 4.7.

The downstream figures (16 feed-correction segments at eps_MSE 1e-12, the 5-axis cycle time and
tracking errors) are the thesis' for this curve, so it stays the thesis' fit: ``FitOptions.thesis``
with 21 initial control points (Sec. 4.7), no chord tolerance (the chords of 100 points on two
turns leave the helix by up to 0.03 mm, so no faithful curve meets 0.005) and alpha = 0 (the helix'
own jerk |C_uuu| = 3.1e4 mm makes the printed alpha = 1e-8 shrink it by more than e_max). Started
there the fit holds its tolerances at once, on the knots of Eq. 3.35. The default fit of the same
data is ``spiral_fit``.
"""
from __future__ import annotations

NAME = "spiral_toolpath"
CASE = "spiral"
DESCRIPTION = ("5-axis spiral fitted as in the thesis (Eq. 4.96, u in [0, 4 pi]): cubic double spline of 21 control "
               "points, e_max 0.02 mm, 1 mrad; with arc-length table")


def options():
    from nurbs_cnc.core.fitting import FitOptions

    return FitOptions.thesis(initial_control_points=21, alpha=0.0, tol_chord=None)


def document():
    """The fitted toolpath document (cached in nurbs_cnc/examples/data, see ``_cache``)."""
    from nurbs_cnc.examples import _cache

    return _cache.load(NAME)


def build():
    return document()
