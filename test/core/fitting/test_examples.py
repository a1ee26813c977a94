"""The example cases: every CL example fits with the default options and holds the safety rule
(checked with scipy's BSpline, not the fitter's code); the committed fits equal fresh ones; the fan
has the shape others rely on."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import find_peaks

from independent import check

from nurbs_cnc import examples
from nurbs_cnc.core.fitting import FitOptions, fit_toolpath
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.examples import _cache, fan, fan_half, fan_toolpath, spiral_toolpath, toolpath1_toolpath
from nurbs_cnc.io.cl_files import parse_csv

CL_EXAMPLES = ["toolpath1", "spiral", "fan", "fan_half", "rounded_square"]


@pytest.mark.parametrize("name", CL_EXAMPLES)
def test_every_cl_example_fits_with_the_defaults_and_holds_the_safety_rule(name):
    """The issue's first check: no example needs options of its own any more. The committed
    default fit (``<name>_fit``) is converged, meets e_max and 1 mrad at the points, and, measured
    independently both ways, stays within tol + h_k of the polyline between the points."""
    module = __import__(f"nurbs_cnc.examples.{name}", fromlist=["cl_data"])
    cl = module.cl_data()
    document = examples.build(f"{name}_fit")
    report = document.fit_report
    assert report["status"] == "converged" and report["weighting"] == "scale_free"
    assert report["max_error"] <= 0.02
    if cl.tool_axes is not None:
        assert report["max_orientation_error"] <= 1e-3
    measured = check(document, cl.positions, cl.tool_axes, tol=0.02, tol_orientation=1e-3)
    assert measured.point_error <= 0.02 + 1e-4
    assert measured.worst_ratio <= 1.0, measured
    if cl.tool_axes is not None:
        assert measured.axis_ratio <= 1.0, measured
    # And the report says what the independent check finds (to the sampling).
    assert measured.curve_to_polyline == pytest.approx(report["max_deviation"], abs=2e-3)
    assert measured.polyline_to_curve == pytest.approx(report["max_polyline_deviation"], abs=2e-3)


@pytest.mark.parametrize("name", sorted(_cache.CASES))
def test_cached_fit_equals_a_fresh_fit(name):
    # Regenerate with `python -m nurbs_cnc.examples._cache` after changing the fitter. The same
    # pass sequence and counts are required; values to 1e-9 (another CPU's LAPACK may round
    # differently in the last bits; on the machine that wrote the files they are identical).
    cached, fresh = _cache.load(name), _cache.fresh_document(name)
    assert cached.degree == fresh.degree and cached.knots.size == fresh.knots.size
    np.testing.assert_allclose(cached.knots, fresh.knots, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cached.tool_tip, fresh.tool_tip, rtol=1e-9, atol=1e-9)
    if fresh.tool_axis_top is not None:
        np.testing.assert_allclose(cached.tool_axis_top, fresh.tool_axis_top, rtol=1e-9, atol=1e-9)
    a, b = cached.fit_report, fresh.fit_report
    assert [h["control_points"] for h in a["history"]] == [h["control_points"] for h in b["history"]]
    for key in ("max_error", "mean_error", "chord_error_sum", "length"):
        assert a[key] == pytest.approx(b[key], rel=1e-7)
    assert cached.length == pytest.approx(fresh.length, rel=1e-9)


@pytest.mark.parametrize("name", ["toolpath1", "spiral", "fan", "fan_half", "rounded_square"])
def test_cl_examples_parse_back_exactly(name):
    module = __import__(f"nurbs_cnc.examples.{name}", fromlist=["cl_data"])
    text = examples.build(name)
    cl = parse_csv(text, source=name)
    ref = module.cl_data()
    np.testing.assert_array_equal(cl.positions, ref.positions)
    if ref.tool_axes is None:
        assert cl.tool_axes is None
    else:
        np.testing.assert_array_equal(cl.tool_axes, ref.tool_axes)


def test_fitted_examples_are_registered_documents():
    for name in _cache.CASES:
        doc = examples.build(name)
        assert doc.arc_length is not None and doc.arc_length.eps == 1e-12
        assert doc.fit_report["status"] == "converged"
        assert "elapsed_s" not in doc.fit_report
    assert spiral_toolpath.document().spline().has_orientation
    # The thesis' reproductions: toolpath 1 from 16 to 17 control points, the spiral's 21.
    assert toolpath1_toolpath.document().fit_report["control_points"] == 17
    assert spiral_toolpath.document().fit_report["control_points"] == 21
    for name in _cache.THESIS:
        assert examples.build(name).fit_report["weighting"] == "thesis"


def test_fan_data_and_fit_shape():
    q = fan.positions()
    assert q.shape == (89, 3) and np.all(q[:, 2] == 0)
    size = np.ptp(q, axis=0)[:2]
    assert np.all(np.abs(size - 125) < 2)                      # about 125 x 125 mm (Sec. 4.7)
    np.testing.assert_allclose(q[::-1, 0], q[:, 0], atol=1e-9)   # mirror image about the fan's axis
    np.testing.assert_allclose(q[::-1, 1] + q[:, 1], 2 * q[44, 1], atol=1e-9)
    # Inside the X-Y table's strokes with a 20 mm margin on every side (room for tracking errors).
    machine = load_machine("xy_table")
    for i, axis in enumerate(machine.axes):
        low, high = axis.stroke
        assert low + 20 <= q[:, i].min() and q[:, i].max() <= high - 20, axis.name
    doc = fan_toolpath.document()
    tip = doc.spline().tool_tip
    assert tip.degree == 5 and 50 <= tip.n_control_points <= 60  # the thesis: 55
    assert doc.length == pytest.approx(602.075, abs=3.0)        # the thesis: 602.075 mm
    report = doc.fit_report
    assert report["max_error"] <= 0.02 and report["weights"] == {"gamma": 1.0, "beta": 1e3, "alpha": 1e-13}
    # Four sharp turns of the thesis' order: four curvature peaks of 0.3-0.4 1/mm (rounding radii
    # of ~3 mm), at the parameters of the turn points, and no more than 0.1 1/mm away from them
    # (the rounded pivot corner: 1/18 mm).
    u = np.linspace(0, 1, 200001)
    kappa = tip.curvature(u)
    peaks, _ = find_peaks(kappa, height=0.15, distance=2000)
    assert peaks.size == 4
    assert np.all((kappa[peaks] >= 0.3) & (kappa[peaks] <= 0.4)), kappa[peaks]
    # ... within 1.5 mm along the path of the turn points (the data point nearest each peak of the
    # data's own curvature).
    table = doc.arc_length
    along = np.interp(np.concatenate([u[peaks], _foot_parameters(tip, q)[fan.turn_indices()]]), table.u, table.s)
    np.testing.assert_allclose(along[:4], along[4:], atol=1.5)
    away = np.ones(u.size, bool)
    for p in peaks:
        away[max(p - 6000, 0): p + 6000] = False
    assert kappa[away].max() < 0.1
    # The data themselves turn that sharply: the circle through the three points at each turn.
    for k in fan.turn_indices():
        a, b, c = q[k - 1, :2], q[k, :2], q[k + 1, :2]
        (x1, y1), (x2, y2) = b - a, c - a
        area2 = abs(x1 * y2 - y1 * x2)
        circle = 2 * area2 / (np.linalg.norm(b - a) * np.linalg.norm(c - b) * np.linalg.norm(c - a))
        assert 0.25 <= circle <= 0.31, (k, circle)
    # No loops: the fitted length exceeds the polyline by less than 0.2 %.
    assert doc.length < 1.002 * np.linalg.norm(np.diff(q, axis=0), axis=1).sum()


def test_thesis_jerk_weight_cannot_hold_the_fan_turns():
    """Why the fan is fitted with alpha = 1e-13, not the thesis' 1e-8 (fan.py): the jerk weight,
    not the number of control points, limits the error. With every data point as a control point
    the alpha = 1e-8 fit misses the data by > 1 mm and rounds the 0.3 1/mm turns below 0.2; at
    1e-12 the error stays above e_max on a floor it reaches at 65 control points; 1e-13 holds it."""
    cl, options = fan.cl_data(), fan_toolpath.options()
    u = np.linspace(0, 1, 100001)
    best = {}
    for alpha in (1e-8, 1e-12, 1e-13):
        result = fit_toolpath(cl, options, alpha=alpha, tol_position=1e-6, max_control_points=89)
        best[alpha] = result
        print(f"alpha {alpha:g}: best max error {result.report.max_error:.4f} mm at {result.report.control_points} "
              f"control points, peak curvature {result.tool_tip.curvature(u).max():.3f} 1/mm")
    assert best[1e-8].report.max_error > 1.0 and best[1e-8].tool_tip.curvature(u).max() < 0.2
    assert best[1e-12].report.max_error > options.tol_position
    # A floor: the last 24 of the 89 control points leave the error where it is.
    floor = [h.max_error for h in best[1e-12].report.history if h.control_points >= 65]
    assert len(floor) >= 20 and max(floor) < 1.05 * min(floor)
    assert best[1e-13].report.max_error < 0.75 * options.tol_position


def _foot_parameters(curve, q):
    u = np.linspace(0, 1, 100001)
    C = curve(u)
    return np.array([u[np.argmin(np.linalg.norm(C - p, axis=1))] for p in q])


def test_fan_half_is_the_fit_study_size():
    h = fan_half.cl_data().positions
    assert h.shape == (45, 3)
    np.testing.assert_allclose(np.ptp(h, axis=0)[:2], [370, 185], atol=6)
    first = fan.positions()[:45]
    np.testing.assert_allclose(h / (370 / np.ptp(first[:, 0])), first - first.min(axis=0), atol=1e-12)
