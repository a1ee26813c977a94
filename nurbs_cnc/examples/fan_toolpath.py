"""The fan fitted like the thesis' fan: the quintic of 55 control points other stages use
(interpolation, feed, X-Y loop, ROS demo).

    from nurbs_cnc.examples import fan_toolpath
    doc = fan_toolpath.document()       # ToolpathDocument (cached fit, arc-length table at 1e-12)
    spline = doc.spline()               # DoubleSpline; spline.tool_tip is the NurbsCurve

Settings (the thesis' method with three changes, each a reproduction choice): quintic, e_max =
0.02 mm, no chord tolerance, alpha = 1e-13 instead of 1e-8, and at the end, besides the end point,
the start's first-order condition C'(u_m) = S_c t (the rib's direction at the chord-length speed
S_c, ``fan.end_condition``). The printed alpha cannot hold turns of this size: with u in [0, 1] on
a 600 mm path, C_uuu = L^3 C_sss and the jerk objective of a turn of radius rho and angle theta is
~L^5 theta / rho^3, so alpha = 1e-8 weighs a 3 mm turn at ~5e4 against point errors of 4e-4 mm^2:
with all 89 control points the fit rounds the turns to 0.15 1/mm and misses the data by 2 mm;
1e-13 is the largest decade that holds 0.02 mm. Without the end condition the free last span's
parameter speed sinks to 0.2 S_c over the passes of parameter correction, and every
interpolator's error gathers there. -> 55 control points, 601.95 mm (the thesis: 55, 602.075 mm).
The default fit of the same data (cubic, scale-free weights) is ``fan_fit``.
"""
from __future__ import annotations

NAME = "fan_toolpath"
CASE = "fan"
DESCRIPTION = ("Fan-shaped X-Y toolpath fitted like the thesis' fan: quintic, 55 control points, 602.0 mm, four "
               "sharp turns (curvature peaks 0.31-0.33 1/mm), alpha 1e-13; with arc-length table")


def options():
    from nurbs_cnc.core.fitting import FitOptions
    from nurbs_cnc.examples.fan import end_condition

    return FitOptions.thesis(degree=5, alpha=1.0e-13, tol_chord=None, constraints=(end_condition(),))


def document():
    """The fitted toolpath document (cached in nurbs_cnc/examples/data, see ``_cache``)."""
    from nurbs_cnc.examples import _cache

    return _cache.load(NAME)


def build():
    return document()
