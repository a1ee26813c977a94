"""The pieces of the safety rule on exact geometry: the chord allowance of points on a circle, the
deviation of an exact circle (a rational quadratic NURBS) from its inscribed polyline, corners and
long spans, the knot-removal bound and the knot density."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.fitting.deviation import polyline_deviation
from nurbs_cnc.core.fitting.knot_removal import knot_density, redistributed_knots, removal_bounds
from nurbs_cnc.core.fitting.polyline import SAGITTA_MARGIN, cl_polyline, position_allowance
from nurbs_cnc.core.geometry import NurbsCurve, insert_knot


def _circle(radius=50.0):
    """The full circle as a rational quadratic NURBS (nine control points, weights 1, 1/sqrt 2)."""
    w = np.sqrt(0.5)
    P = radius * np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]], float)
    knots = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float) / 4
    return NurbsCurve(np.column_stack([P, np.zeros(9)]), knots, 2, weights=[1, w, 1, w, 1, w, 1, w, 1])


def _circle_parameter(curve, angles):
    u = np.linspace(0, 1, 400001)
    C = curve(u)
    a = np.unwrap(np.arctan2(C[:, 1], C[:, 0]))
    a -= a[0]
    return np.interp(angles, a, u)


def test_the_allowance_of_points_on_a_circle_is_its_sagitta():
    R, step = 50.0, np.radians(10)
    th = np.arange(0, 2 * np.pi + 1e-9, step)
    q = np.column_stack([R * np.cos(th), R * np.sin(th), np.zeros_like(th)])
    h = position_allowance(q, closed=True)
    np.testing.assert_allclose(h / SAGITTA_MARGIN, R * (1 - np.cos(step / 2)), rtol=1e-2)
    line = np.column_stack([np.linspace(0, 90, 10), np.zeros(10), np.zeros(10)])
    assert np.all(position_allowance(line, closed=False) == 0)


def test_corners_and_long_spans_get_no_allowance_and_long_spans_get_samples():
    square = np.array([[0, 0, 0], [10, 0, 0], [20, 0, 0], [20, 10, 0], [20, 20, 0], [10, 20, 0], [0, 20, 0],
                       [0, 10, 0], [0, 0, 0]], float)
    poly = cl_polyline(square, None, closed=True, tol=0.02)
    assert set(poly.corners.tolist()) >= {2, 4, 6}          # the 90 deg turns (the seam's too)
    assert np.all(poly.allowance == 0)
    arc = np.radians(np.linspace(0, 90, 31))
    quarter = np.column_stack([5 * np.cos(arc), 5 * np.sin(arc), np.zeros(31)])
    path = np.vstack([quarter[::-1] + [0, -5, 0], [[200.0, 0.0, 0.0]]])  # a dense arc, then a 195 mm line
    poly = cl_polyline(path, None, closed=False, tol=0.02)
    assert poly.points.shape[0] > path.shape[0]              # samples on the long line
    assert poly.allowance[-1] == 0 and np.count_nonzero(poly.origin < 0) == poly.points.shape[0] - path.shape[0]


def test_an_exact_circle_leaves_its_inscribed_polyline_by_the_sagitta_both_ways():
    R, step = 50.0, np.radians(15)
    circle = _circle(R)
    th = np.arange(0, 2 * np.pi + 1e-9, step)
    q = np.column_stack([R * np.cos(th), R * np.sin(th), np.zeros_like(th)])
    poly = cl_polyline(q, None, closed=True, tol=0.02, resample_long_spans=False)
    d = polyline_deviation(circle, None, _circle_parameter(circle, th), poly, tol_position=0.02)
    sagitta = R * (1 - np.cos(step / 2))
    assert d.curve_to_polyline == pytest.approx(sagitta, rel=2e-3)
    assert d.polyline_to_curve == pytest.approx(sagitta, rel=2e-3)
    # Within tol + h_k: the ratio is the sagitta over (tol + 1.25 x the cubic's estimate of it).
    assert d.violation == pytest.approx(sagitta / (0.02 + poly.allowance.max()), rel=1e-2) and d.violation < 1
    assert d.out_of_bounds == 0.0
    # The same circle against the polyline of a square around it: far out, flagged.
    square = np.array([[R, 0, 0], [R, R, 0], [-R, R, 0], [-R, -R, 0], [R, -R, 0], [R, 0, 0]])
    bad = polyline_deviation(circle, None, np.array([0, 0.125, 0.375, 0.625, 0.875, 1]),
                             cl_polyline(square, None, closed=True, tol=0.02, resample_long_spans=False), 0.02)
    assert bad.violation > 100


def test_the_removal_bound_is_zero_for_an_inserted_knot_and_positive_for_a_needed_one():
    rng = np.random.default_rng(3)
    knots = np.r_[[0.0] * 4, [0.3, 0.6], [1.0] * 4]
    curve = NurbsCurve(rng.normal(size=(6, 3)) * 10, knots, 3)
    refined = insert_knot(curve, 0.45)                      # the curve unchanged, one knot more
    values, bounds = removal_bounds(refined)
    np.testing.assert_allclose(values, [0.3, 0.45, 0.6])
    assert bounds[1] < 1e-9 and bounds[0] > 1e-3 and bounds[2] > 1e-3


def test_the_knot_density_follows_the_fourth_derivative():
    # Knots equidistribute |f^(p+1)|^(1/(p+1)): a cubic fit of a curve that bends only in its
    # second half gets most of its knots there.
    t = np.linspace(0, 1, 41)
    knots = np.r_[[0.0] * 4, t[1:-1], [1.0] * 4]
    x = np.linspace(0, 1, knots.size - 4)
    P = np.column_stack([x, np.where(x > 0.5, np.sin(12 * (x - 0.5)) * (x - 0.5), 0.0), np.zeros_like(x)])
    breaks, G = knot_density([NurbsCurve(P, knots, 3)], [0.02])
    inner = redistributed_knots(breaks, G, 20, 3)
    assert inner.size == 16 and np.count_nonzero(inner > 0.5) >= 12
