"""The spiral fitted: the cubic, 21-control-point double-spline toolpath of the ``spiral`` CL data."""
from __future__ import annotations

NAME = "spiral_toolpath"
DESCRIPTION = ("5-axis spiral fitted (Eq. 4.96, u in [0, 4 pi]): cubic double spline of 21 control points (as the thesis), e_max 0.02 mm, 1 mrad; "
               "with arc-length table")


def document():
    """The fitted toolpath document (cached in nurbs_cnc/examples/data, see ``_cache``)."""
    from nurbs_cnc.examples import _cache

    return _cache.load(NAME)


def build():
    return document()
