"""The thesis' cases through fit_toolpath with the thesis' method (FitOptions.thesis()): toolpath 1,
the spiral, the closed rounded square; and what the loop reports when it misses."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nurbs_cnc.core.errors import ConvergenceError
from nurbs_cnc.core.fitting import FitOptions, FitStatus, fit_toolpath
from nurbs_cnc.examples import rounded_square, spiral, spiral_toolpath, toolpath1

SEED_TP1 = dict(control_points=33, iterations=17, mean_error_mm=0.00448, max_error_mm=0.0129,
                chord_error_sum_mm=0.00450, max_orientation_error_mrad=0.9001)  # seed_cases.yaml


def _check_result(result, cl, tol_position, tol_orientation, tol_chord=None):
    r = result.report
    assert result.ok and r.status == "converged"
    assert r.max_error <= tol_position
    assert result.point_errors.max() == pytest.approx(r.max_error)
    if tol_chord is not None:
        assert r.chord_error_sum <= tol_chord
    assert r.max_orientation_error <= tol_orientation
    # Independent check of the reported errors: distances of the data to a dense sampling of the
    # fitted curve bound the point error from above, and the orientation at the reported parameters.
    u = np.linspace(0, 1, 200001)
    C = result.tool_tip(u)
    for k in np.linspace(0, cl.n_points - 1, 25).astype(int):
        dense = np.min(np.linalg.norm(C - cl.positions[k], axis=1))
        assert dense <= r.max_error + 1e-4
    spline = result.spline
    O = spline.orientation(result.parameters, 0)[0]
    ref = cl.tool_axes / np.linalg.norm(cl.tool_axes, axis=1, keepdims=True)
    angle = np.arccos(np.clip(np.sum(O * ref, axis=1), -1, 1))
    assert angle.max() <= tol_orientation * (1 + 1e-6)
    # History: one node per pass at these sizes (the thesis' scheme), counts increasing by one.
    counts = [h.control_points for h in r.history]
    assert counts[0] == r.initial_control_points and counts[-1] == r.control_points
    assert np.all(np.diff(counts) == 1)
    assert r.iterations == len(r.history) - 1


def test_toolpath1_meets_all_three_tolerances_from_16_control_points():
    cl = toolpath1.cl_data()
    result = fit_toolpath(cl, FitOptions.thesis())
    r = result.report
    assert r.initial_control_points == 16  # floor(300 / 20) + 1, as in the thesis
    _check_result(result, cl, 0.02, 0.001, tol_chord=0.005)
    # The substitute strip is a cubic polynomial curve in u (Eq. 3.69 with z' replaced), so far
    # fewer than the thesis' 33 control points are needed; reported side by side in the report.
    assert r.control_points <= SEED_TP1["control_points"]
    assert r.degree == 3 and r.points == 300 and not r.closed
    assert r.length == pytest.approx(150.918, abs=1e-3)


def test_spiral_meets_tolerances_and_length():
    cl = spiral.cl_data()
    result = fit_toolpath(cl, spiral_toolpath.options())
    _check_result(result, cl, 0.02, 0.001)
    r = result.report
    assert r.length == pytest.approx(273.860, rel=5e-4)   # the thesis' figure, within 0.05 %
    assert r.length == pytest.approx(spiral.ANALYTIC_LENGTH, rel=5e-4)
    assert r.control_points == 21                         # the thesis' count, held at once


def test_closed_rounded_square_meets_tolerances_with_c2_seam():
    cl = rounded_square.cl_data()
    assert cl.n_points == 613
    result = fit_toolpath(cl, FitOptions.thesis(alpha=1e-10))  # see rounded_square.py for the alpha
    r = result.report
    assert r.closed and r.initial_control_points == 31
    _check_result(result, cl, 0.02, 0.001, tol_chord=0.005)
    scale = np.abs(result.tool_tip.derivatives(np.linspace(0, 1, 2001), 2)).max(axis=(1, 2))
    assert r.seam.order == 2
    # C, C', C'' continuous across the seam (rounding only), for the tool tip and the tool axis.
    assert r.seam.jumps[0] <= 1e-9
    assert r.seam.jumps[1] <= 1e-9 * scale[1] and r.seam.jumps[2] <= 1e-9 * scale[2]
    assert max(r.seam.tool_axis_jumps) <= 1e-6


@pytest.mark.parametrize("options", [FitOptions(), FitOptions.thesis()], ids=["default", "thesis"])
def test_cap_returns_the_best_fit_with_its_errors_and_where(options):
    cl = toolpath1.cl_data()
    result = fit_toolpath(cl, options, tol_position=1e-5, max_control_points=20)
    assert result.status is FitStatus.MAX_CONTROL_POINTS and not result.ok
    r = result.report
    assert r.control_points <= 20 and "cap of 20 control points" in r.message
    assert "max point error" in r.message and "weights hold it" not in r.message
    best = min(r.history, key=lambda h: h.max_error)
    assert r.max_error == pytest.approx(best.max_error)
    # Where and what: the worst point, its arc length, the measure, and the options that help.
    k = r.where["point"]
    assert r.where["measure"] == "point error" and r.where["value"] == pytest.approx(result.point_errors.max())
    assert result.point_errors[k] == pytest.approx(result.point_errors.max())
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(cl.positions, axis=0), axis=1))][k]
    assert r.where["s_mm"] == pytest.approx(s)
    assert f"at point {k} (s = {s:.6g} mm along the path)" in r.message
    assert "--max-control-points" in r.message and "--tol-position" in r.message
    with pytest.raises(ConvergenceError) as info:
        result.raise_for_status()
    assert info.value.best is result


def test_progress_callback_sees_every_pass_and_can_cancel():
    seen = []
    options = dataclasses.replace(spiral_toolpath.options(), initial_control_points=None)  # the 5 % start: many passes
    result = fit_toolpath(spiral.cl_data(), options, progress=lambda rec: seen.append(rec) or None)
    assert len(seen) > 3 and [s.iteration for s in seen] == list(range(len(result.report.history)))
    stop = fit_toolpath(spiral.cl_data(), options, progress=lambda rec: rec.iteration < 2)
    assert stop.status is FitStatus.CANCELLED and len(stop.report.history) == 3


def test_three_axis_data_give_a_single_spline(helix):
    result = fit_toolpath(helix(80), tol_chord=None, alpha=0.0)
    assert result.ok and result.tool_axis_top is None and result.orientation_errors is None
    assert result.report.max_orientation_error is None and result.report.tool_axis_length is None
    assert result.spline.tool_axis_top is None


def test_planar_points_fit_in_two_dimensions():
    t = np.linspace(0, np.pi, 50)
    result = fit_toolpath(np.column_stack([30 * np.cos(t), 30 * np.sin(t)]), tol_chord=None)
    assert result.ok and result.tool_tip.dimension == 2


def test_a_cap_reached_near_interpolation_names_the_weights():
    """The fan's 3 mm turns under Eq. 3.66 as printed with alpha = 1e-8: even 86 control points
    for 89 points miss by ~2 mm (and leave the data's bounding box), and the message points at
    the weighting and at alpha, with values to try."""
    from nurbs_cnc.examples import fan

    result = fit_toolpath(fan.cl_data(), FitOptions.thesis(degree=5, tol_chord=None))
    assert result.status in (FitStatus.MAX_CONTROL_POINTS, FitStatus.OUT_OF_BOUNDS) and not result.ok
    assert result.report.max_error > 1.0 and result.report.control_points >= 0.75 * 89
    message = result.report.message
    assert "the weights hold it" in message and "--weighting scale_free" in message
    assert "--alpha 1e-10" in message and "--beta 10" in message
