"""Toolpath 1 fitted: the double-spline toolpath of the ``toolpath1`` CL data (thesis settings)."""
from __future__ import annotations

NAME = "toolpath1_toolpath"
DESCRIPTION = ("Toolpath 1 fitted (Sec. 3.4.4): cubic double spline of the substitute ruled-surface strip, "
               "gamma 1, alpha 1e-8, beta 1e3; with arc-length table")


def document():
    """The fitted toolpath document (cached in nurbs_cnc/examples/data, see ``_cache``)."""
    from nurbs_cnc.examples import _cache

    return _cache.load(NAME)


def build():
    return document()
