"""The example cases: the committed fits equal fresh ones; the fan has the shape others rely on."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import find_peaks

from nurbs_cnc import examples
from nurbs_cnc.examples import _cache, fan, fan_half, fan_toolpath, spiral_toolpath, toolpath1_toolpath
from nurbs_cnc.io.cl_files import parse_csv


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
    for name in ("toolpath1_toolpath", "spiral_toolpath", "fan_toolpath"):
        doc = examples.build(name)
        assert doc.arc_length is not None and doc.arc_length.eps == 1e-12
        assert doc.fit_report["status"] == "converged"
        assert "elapsed_s" not in doc.fit_report
    assert spiral_toolpath.document().spline().has_orientation
    assert toolpath1_toolpath.document().fit_report["control_points"] == 17


def test_fan_data_and_fit_shape():
    q = fan.positions()
    assert q.shape == (89, 3) and np.all(q[:, 2] == 0)
    size = np.ptp(q, axis=0)[:2]
    assert np.all(np.abs(size - 125) < 6)                      # about 125 x 125 mm
    doc = fan_toolpath.document()
    tip = doc.spline().tool_tip
    assert tip.degree == 5 and 50 <= tip.n_control_points <= 60  # the thesis: 55
    assert doc.length == pytest.approx(602.075, abs=3.0)        # the thesis: 602.075 mm
    report = doc.fit_report
    assert report["max_error"] <= 0.02 and report["weights"] == {"gamma": 1.0, "beta": 1e3, "alpha": 1e-16}
    # Four sharp turns: the curvature has four peaks above 2 1/mm (the feed study's k*), at the
    # parameters of the turn points, and stays below 1 1/mm away from them.
    u = np.linspace(0, 1, 200001)
    kappa = tip.curvature(u)
    peaks, _ = find_peaks(kappa, height=2.0, distance=2000)
    assert peaks.size == 4
    turns = np.array([14, 26, 62, 74])  # indices of the turn points in the data
    fit_u = np.interp(turns, np.arange(89), _foot_parameters(tip, q))
    np.testing.assert_allclose(u[peaks], fit_u, atol=2e-3)
    away = np.ones(u.size, bool)
    for p in peaks:
        away[max(p - 3000, 0): p + 3000] = False
    assert kappa[away].max() < 1.0
    # No loops: the fitted length exceeds the polyline by less than 0.2 %.
    assert doc.length < 1.002 * np.linalg.norm(np.diff(q, axis=0), axis=1).sum()


def _foot_parameters(curve, q):
    u = np.linspace(0, 1, 100001)
    C = curve(u)
    return np.array([u[np.argmin(np.linalg.norm(C - p, axis=1))] for p in q])


def test_fan_half_is_the_fit_study_size():
    h = fan_half.cl_data().positions
    assert h.shape == (45, 3)
    np.testing.assert_allclose(np.ptp(h, axis=0)[:2], [370, 185], atol=6)
    first = fan.positions()[:45]
    np.testing.assert_allclose(h / (370 / np.ptp(first[:, 0])), first - [first[:, 0].min(), 0, 0])
