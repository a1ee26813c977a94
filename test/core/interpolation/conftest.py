"""Toolpaths and displacement profiles for the interpolation tests.

* ``fan_toolpath``: a fan-like quintic built here (the thesis' 89 fan points are not published): a
  four-blade rose, 125 x 125 mm, 605.5 mm long, 55 control points, whose four blade tips are its
  sharpest turns. Its turns are gentle enough (0.08 1/mm) for Eq. 4.93 to measure the interpolators
  rather than the chord over 2 Ts; natural interpolation fluctuates by 35 % on it, as in Table 4.1.
  (The fitter's fan, ``nurbs_cnc.examples.fan_toolpath``, has turns of 0.3 1/mm and a less even
  parameterization; see test_study.py.)
* ``spiral_toolpath``: the tool tip of Eq. 4.96 over u in [0, 4 pi] (seed length note), 100 points
  linear in u, 21 control points (Sec. 4.7).
* ``displacement``: s(k) of the feed engineer's rest-to-rest limited-jerk profile at constant feed.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import make_lsq_spline

from nurbs_cnc.core.feed.constraints import ConstraintCurve
from nurbs_cnc.core.feed.planner import FeedScheduler
from nurbs_cnc.core.geometry import NurbsCurve
from nurbs_cnc.core.geometry.arclength import arc_length

FAN = dict(feed=50.0, A=4905.0, J=5.0e4, Ts=1e-3)       # Sec. 4.7, seed fan_toolpath.interpolation_study
SPIRAL = dict(feed=84.0, A=1000.0, J=1.0e4, Ts=1e-3)    # Sec. 4.7: tangential limits, peak feed of Fig. 4.21


def _uniform_knots(n_ctrl: int, p: int) -> np.ndarray:
    return np.r_[np.zeros(p + 1), np.linspace(0.0, 1.0, n_ctrl - p + 1)[1:-1], np.ones(p + 1)]


def build_fan(n_ctrl: int = 55, degree: int = 5, a: float = 62.5, n_points: int = 400) -> NurbsCurve:
    """Four-blade rose r = a cos(2 theta) about (a, a): 125 x 125 mm, 605.5 mm, its four blade tips the
    sharpest turns (0.08 1/mm). Points at equal polar angle, parameterized uniformly (t = theta / 2 pi),
    so the parametric speed a (cos^2 2theta + 4 sin^2 2theta)^(1/2) halves at every tip."""
    t = np.linspace(0.0, 1.0, n_points)
    theta = np.pi / 4 + 2 * np.pi * t                                # start on the centre crossing
    r = a * np.cos(2 * theta)
    Q = np.column_stack([a + r * np.cos(theta), a + r * np.sin(theta)])
    U = _uniform_knots(n_ctrl, degree)
    return NurbsCurve(make_lsq_spline(t, Q, U, k=degree).c, U, degree)


def build_sharpened_rose(c: float, n_ctrl: int = 55, degree: int = 5, n_points: int = 400) -> NurbsCurve:
    """The rose with its blade tips sharpened: r = cos(2 theta) (1 + c cos(4 theta)), scaled to a
    125 mm box, points at equal polar angle parameterized uniformly as in :func:`build_fan`. c = 0.1:
    590 mm, tip curvature 0.10 1/mm, parametric speed 0.67-1.14 of the length (natural interpolation
    33.5 % max / 13.6 % mean, the thesis' 35 / 10 %)."""
    t = np.linspace(0.0, 1.0, n_points)
    theta = np.pi / 4 + 2 * np.pi * t
    r = np.cos(2 * theta) * (1 + c * np.cos(4 * theta))
    Q = np.column_stack([r * np.cos(theta), r * np.sin(theta)])
    Q = Q * (125.0 / np.ptp(Q, axis=0).max())
    Q = Q - Q.min(axis=0)
    U = _uniform_knots(n_ctrl, degree)
    return NurbsCurve(make_lsq_spline(t, Q, U, k=degree).c, U, degree)


def build_spiral(n_ctrl: int = 21, degree: int = 5) -> NurbsCurve:
    t = np.linspace(0.0, 1.0, 100)
    u = 4 * np.pi * t
    Q = np.column_stack([15 * np.cos(u) + 5 * np.sin(u), 15 * np.sin(u) - 5 * np.cos(u), 15 * u])   # Eq. 4.96
    U = _uniform_knots(n_ctrl, degree)
    return NurbsCurve(make_lsq_spline(t, Q, U, k=degree).c, U, degree)


def constant_feed_displacement(length: float, feed: float, A: float, J: float, Ts: float) -> np.ndarray:
    """s(k), k = 0..N: rest to rest over ``length`` at ``feed`` with limited jerk (feed engineer's planner)."""
    plan = FeedScheduler().plan(ConstraintCurve.from_feed([0.0, length], [feed, feed], A, J, Ts=Ts))
    _, s = plan.profile.sample(Ts)
    return s


@pytest.fixture(scope="session")
def fan_toolpath():
    curve = build_fan()
    return curve, arc_length(curve, 1e-12)


@pytest.fixture(scope="session")
def spiral_toolpath():
    curve = build_spiral()
    return curve, arc_length(curve, 1e-12)


@pytest.fixture(scope="session")
def fan_displacement(fan_toolpath):
    return constant_feed_displacement(fan_toolpath[1].length, FAN["feed"], FAN["A"], FAN["J"], FAN["Ts"])


@pytest.fixture(scope="session")
def displacement():
    """``displacement(length, feed, A, J, Ts)`` -> s(k)."""
    return constant_feed_displacement


@pytest.fixture
def line_curve():
    """``line_curve(h, direction=(3, 4), spans=16)``: C(u) = direction * h(u) on [0, 1] with h a cubic
    polynomial (ascending coefficients, h(0) = 0), written exactly as a cubic B-spline with ``spans``
    uniform knot spans; its arc length is |direction| h(u)."""

    def make(h, direction=(3.0, 4.0), spans=16):
        h = np.asarray(h, dtype=float)
        U = _uniform_knots(spans + 3, 3)
        x = np.linspace(0.0, 1.0, 10 * spans + 1)
        hx = np.polynomial.polynomial.polyval(x, h)
        spline = make_lsq_spline(x, hx[:, None] * np.asarray(direction)[None, :], U, k=3)   # exact: h is in the space
        curve = NurbsCurve(spline.c, U, 3)
        assert np.abs(curve(x) - hx[:, None] * np.asarray(direction)).max() < 1e-12
        return curve

    return make


@pytest.fixture(scope="session")
def sharpened_rose():
    """``sharpened_rose(c)`` -> (curve, arc-length table at 1e-12); see :func:`build_sharpened_rose`."""
    def build(c: float):
        curve = build_sharpened_rose(c)
        return curve, arc_length(curve, 1e-12)

    return build
