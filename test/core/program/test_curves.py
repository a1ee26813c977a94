"""Exact NURBS of lines, arcs and tool-axis turns, evaluated by geomdl and scipy (not by our own
NurbsCurve), against the analytic circle, line and helix."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import BSpline

from nurbs_reference import geomdl_points

from nurbs_cnc.core.program.curves import arc_spline, great_circle, helix_spline, line_spline, segment_table


def frame(normal):
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return n, e1, np.cross(n, e1)


@pytest.mark.parametrize("sweep_deg", [30.0, 90.0, 135.0, -200.0, 270.0, 360.0, -360.0, 1080.0])
@pytest.mark.parametrize("normal", [(0, 0, 1), (0, 1, 0), (1, 2, 3)])
def test_arcs_are_the_circle_exactly(sweep_deg, normal):
    n, e1, e2 = frame(normal)
    centre, radius, sweep = np.array([3.0, -2.0, 7.0]), 12.5, math.radians(sweep_deg)
    start = centre + radius * e1
    end = centre + radius * (math.cos(sweep) * e1 + math.sin(sweep) * e2)
    spline = arc_spline(centre, n, start, end, sweep)
    tip = spline.tool_tip
    assert tip.degree == 2 and tip.is_rational
    P = geomdl_points(tip)
    np.testing.assert_allclose(P, tip(np.linspace(0.0, 1.0, P.shape[0])), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(P - centre, axis=1), radius, atol=1e-11)
    np.testing.assert_allclose((P - centre) @ n, 0.0, atol=1e-11)
    angle = np.unwrap(np.arctan2((P - centre) @ e2, (P - centre) @ e1))
    assert np.all(np.sign(np.diff(angle)) == np.sign(sweep))          # one direction, no turning back
    assert angle[-1] - angle[0] == pytest.approx(sweep, abs=1e-9)
    np.testing.assert_allclose(P[[0, -1]], [start, end], atol=1e-12)
    assert segment_table(spline, 1e-12).length == pytest.approx(radius * abs(sweep), rel=1e-12)


def test_a_helix_stays_within_its_tolerance_of_the_helix():
    centre, radius, sweep, rise = np.array([10.0, 5.0, 2.0]), 6.0, 6 * math.pi, -3.0
    start = centre + [radius, 0, 0]
    end = start + [0, 0, rise]
    spline, deviation = helix_spline(centre, [0, 0, 1], start, end, sweep, tolerance=1e-5)
    tip = spline.tool_tip
    b = BSpline(tip.knots, tip.control_points, tip.degree)              # scipy, independent of NurbsCurve
    u = np.linspace(0.0, 1.0, 20001)
    theta = sweep * u
    helix = centre + np.column_stack([radius * np.cos(theta), radius * np.sin(theta), rise * u])
    assert deviation <= 1e-5 and np.max(np.linalg.norm(b(u) - helix, axis=1)) <= 1e-5
    np.testing.assert_array_equal(b(np.array([0.0, 1.0])), [start, end])
    length = segment_table(spline, 1e-12).length
    assert length == pytest.approx(math.hypot(radius * sweep, rise), rel=1e-6)


def test_a_line_whose_tool_axis_turns_keeps_the_tip_on_the_line_and_the_axis_on_the_great_circle():
    a, b = np.array([0.0, 0.0, 0.0]), np.array([30.0, 10.0, -5.0])
    o0, o1 = np.array([0.0, 0.0, 1.0]), np.array([math.sin(1.2), 0.0, math.cos(1.2)])
    H = 10.0
    spline = line_spline(a, b, o0, o1, tool_axis_length=H)
    tip = geomdl_points(spline.tool_tip)
    top = geomdl_points(spline.tool_axis_top)
    chord = (b - a) / np.linalg.norm(b - a)
    offset = tip - a
    np.testing.assert_allclose(np.linalg.norm(offset - np.outer(offset @ chord, chord), axis=1), 0.0, atol=1e-12)
    assert np.all(np.diff(offset @ chord) > 0)
    axis = top - tip
    np.testing.assert_allclose(np.linalg.norm(axis, axis=1), H, atol=1e-12)   # the tool keeps its length
    normal = np.cross(o0, o1) / np.linalg.norm(np.cross(o0, o1))
    np.testing.assert_allclose(axis @ normal, 0.0, atol=1e-12)                  # on the great circle
    angle = np.arctan2(axis @ np.cross(normal, o0), axis @ o0)
    assert np.all(np.diff(angle) > 0) and angle[-1] == pytest.approx(1.2)


def test_a_turn_about_a_standing_tip_has_the_axis_points_arc_as_its_length():
    p = np.array([5.0, 5.0, 5.0])
    o0, o1 = np.array([0.0, 0.0, 1.0]), np.array([0.0, -math.sin(2.5), math.cos(2.5)])   # 143 deg: two spans
    spline = line_spline(p, p, o0, o1, tool_axis_length=10.0)
    np.testing.assert_allclose(geomdl_points(spline.tool_tip), np.tile(p, (400, 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(geomdl_points(spline.tool_axis_top) - p, axis=1), 10.0, atol=1e-12)
    assert segment_table(spline, 1e-12, on_axis=True).length == pytest.approx(25.0, rel=1e-12)
    with pytest.raises(Exception, match="a half turn has no defined direction"):
        great_circle(o0, -o0)


def test_line_tables_are_exact():
    spline = line_spline([0, 0, 0], [3.0, 4.0, 0.0])
    table = segment_table(spline, 1e-12)
    assert table.length == 5.0 and table.u.size == 9
    np.testing.assert_allclose(table.s, 5.0 * table.u)
