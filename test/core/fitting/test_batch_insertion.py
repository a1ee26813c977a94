"""Large inputs with the defaults: a quarter more knots per pass, spread over the path, then the
count brought down again; the result checked against a dense sampling, not the fitter's numbers."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from nurbs_cnc.core.fitting import FitOptions, fit_toolpath
from nurbs_cnc.core.fitting.tolerance_loop import FIT_ROWS, GROWTH
from nurbs_cnc.examples import spiral


def _dense_error(curve, q):
    return cKDTree(curve(np.linspace(0, 1, 400001))).query(q)[0].max()


def test_long_spiral_converges_with_batched_nodes_and_fewer_after_redistribution():
    u = np.linspace(0, 2 * np.pi * 60, 3000)   # 60 turns at 50 points per turn
    q = spiral.tool_tip(u)
    result = fit_toolpath(q, FitOptions(degree=5))
    r = result.report
    assert result.ok and r.max_error <= 0.02
    history = r.history
    batches = [h for h in history if len(h.inserted) > 1]
    assert batches, "no pass inserted more than one node"
    # At most a quarter more per pass, one per knot span, spread over the path (the error is everywhere).
    for h in batches:
        assert len(h.inserted) <= np.ceil(GROWTH * h.control_points)
        assert len(set(h.inserted)) == len(h.inserted)
    assert np.ptp(max(batches, key=lambda h: len(h.inserted)).inserted) > 0.5
    # Few passes for a large count, and the redistribution ends below the loop's peak.
    peak = max(h.control_points for h in history)
    assert len(history) < 40 and r.control_points < peak
    assert any(h.reason == "knot redistribution" for h in history)
    assert _dense_error(result.tool_tip, q) <= 0.02 + 1e-4


def test_dense_data_are_fitted_on_a_subset_and_checked_on_every_point():
    t = np.linspace(0, 1, 3 * FIT_ROWS)
    q = np.column_stack([120 * t, 30 * np.sin(2 * np.pi * t), 5 * np.cos(3 * np.pi * t)])
    result = fit_toolpath(q, FitOptions())
    assert result.ok and result.point_errors.size == q.shape[0]
    assert result.report.max_error <= 0.02
    assert _dense_error(result.tool_tip, q) <= 0.02 + 1e-4
    assert result.report.control_points < 40
