"""What Sec. 3.4.4 claims for the objectives, on the fit-study fan (45 points, 20 control points).

The thesis (Figs. 3.13-3.15): beta > 0 lowers the chord-error sum against plain least squares;
alpha > 0 smooths the curve (lower third derivative) at the price of a larger mean point error.
"""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.fitting import FitOptions, fit_toolpath
from nurbs_cnc.core.geometry import NurbsCurve, gram_matrix
from nurbs_cnc.examples import fan_half


def _study(**weights):
    # As in the thesis: its method (Eq. 3.66 as printed), one node per pass at the worst point until
    # there are 20 control points.
    return fit_toolpath(fan_half.cl_data(), FitOptions.thesis(degree=3, tol_position=1e-9, tol_chord=None,
                                                              max_control_points=20, gamma=1.0, **weights))


def _jerk(curve: NurbsCurve) -> float:
    """int |C_uuu|^2 du by the exact Gram matrix (Eq. 3.65)."""
    P = curve.control_points
    return float(np.sum(P * (gram_matrix(curve.knots, curve.degree, 3) @ P)))


@pytest.fixture(scope="module")
def fits():
    return {name: _study(**w) for name, w in {
        "lsq": dict(beta=0.0, alpha=0.0), "beta1e2": dict(beta=1e2, alpha=0.0), "beta1e3": dict(beta=1e3, alpha=0.0),
        "alpha1e-10": dict(beta=0.0, alpha=1e-10), "alpha1e-8": dict(beta=0.0, alpha=1e-8),
        "alpha1e-6": dict(beta=0.0, alpha=1e-6)}.items()}


def test_study_runs_to_twenty_control_points(fits):
    for result in fits.values():
        assert result.report.control_points <= 20 and result.report.points == 45


def test_chord_weight_lowers_the_chord_error_sum(fits):
    lsq = fits["lsq"].report.chord_error_sum
    assert fits["beta1e2"].report.chord_error_sum < lsq
    assert fits["beta1e3"].report.chord_error_sum < lsq


def test_jerk_weight_lowers_the_third_derivative_and_raises_the_mean_error(fits):
    names = ["lsq", "alpha1e-10", "alpha1e-8", "alpha1e-6"]
    jerk = [_jerk(fits[n].tool_tip) for n in names]
    mean = [fits[n].report.mean_error for n in names]
    assert all(a > b for a, b in zip(jerk, jerk[1:]))
    assert all(a < b for a, b in zip(mean, mean[1:]))
    # The thesis: 1.107 mm (least squares) -> 3.458 mm at alpha = 1e-6 on its 370 x 185 mm fan.
    assert 1.0 < mean[-1] < 10.0
