"""The fan fitted: the quintic toolpath other stages use (interpolation, feed, X-Y loop, ROS demo).

    from nurbs_cnc.examples import fan_toolpath
    doc = fan_toolpath.document()       # ToolpathDocument (cached fit, arc-length table at 1e-12)
    spline = doc.spline()               # DoubleSpline; spline.tool_tip is the NurbsCurve
"""
from __future__ import annotations

NAME = "fan_toolpath"
DESCRIPTION = ("Fan-shaped X-Y toolpath fitted: quintic, 55 control points, 602.0 mm, four sharp turns "
               "(curvature peaks 0.31-0.33 1/mm), alpha 1e-13; with arc-length table")


def document():
    """The fitted toolpath document (cached in nurbs_cnc/examples/data, see ``_cache``)."""
    from nurbs_cnc.examples import _cache

    return _cache.load(NAME)


def build():
    return document()
