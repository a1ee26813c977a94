"""Toolpath 1 fitted with the thesis' method: the reproduction of Sec. 3.4.4 (16 -> 17 control points).

Settings: ``FitOptions.thesis()`` exactly (gamma 1, beta 1e3, alpha 1e-8 in Eq. 3.66 as printed,
e_max 0.02 mm, chord-error sum 0.005, 1 mrad, C2 start, the 5 % rule, one node per pass). The
default fit of the same data is ``toolpath1_fit``.
"""
from __future__ import annotations

NAME = "toolpath1_toolpath"
CASE = "toolpath1"
DESCRIPTION = ("Toolpath 1 fitted with the thesis' method (Sec. 3.4.4): cubic double spline of the substitute "
               "ruled-surface strip, 16 -> 17 control points; with arc-length table")


def options():
    from nurbs_cnc.core.fitting import FitOptions

    return FitOptions.thesis()


def document():
    """The fitted toolpath document (cached in nurbs_cnc/examples/data, see ``_cache``)."""
    from nurbs_cnc.examples import _cache

    return _cache.load(NAME)


def build():
    return document()
