"""Optional user constraints (Eq. 3.42-3.46) hold in the fitted curve."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting import DerivativeConstraint, PositionConstraint, TangentConstraint, fit_toolpath


@pytest.fixture
def wavy():
    t = np.linspace(0, 1, 80)
    return np.column_stack([120 * t, 8 * np.sin(7 * t), 3 * np.cos(5 * t)])


def test_position_constraint_interpolates_the_point(wavy):
    target = wavy[40] + [0, 0.5, 0]
    result = fit_toolpath(wavy, tol_chord=None, tol_position=0.05,
                          constraints=(PositionConstraint(40, tuple(target)), PositionConstraint(20)))
    u = result.parameters
    np.testing.assert_allclose(result.tool_tip(u[20]), wavy[20], atol=1e-9)
    # The parameter of point 40 was corrected after the fit; the constraint held at the one the fit used.
    assert np.min(np.linalg.norm(result.tool_tip(np.linspace(0, 1, 100001)) - target, axis=1)) < 1e-3


def test_tangent_and_derivative_constraints(wavy):
    direction = np.array([1.0, 0.2, 0.0])
    d2 = np.array([0.0, -500.0, 0.0])
    result = fit_toolpath(wavy, tol_position=None, tol_chord=None, initial_control_points=12,
                          constraints=(TangentConstraint(30, tuple(direction)), DerivativeConstraint(79, 2, tuple(d2))))
    assert result.ok and result.report.iterations == 0  # no tolerance: a single fit, at its own parameters
    D = result.tool_tip.derivatives(result.parameters[[30, 79]], 2)
    tangent = D[1][0] / np.linalg.norm(D[1][0])
    assert np.linalg.norm(np.cross(tangent, direction / np.linalg.norm(direction))) < 1e-6
    np.testing.assert_allclose(D[2][1], d2, atol=1e-6)


def test_negative_indices_count_from_the_end(wavy):
    d2 = (0.0, -500.0, 0.0)
    kwargs = dict(tol_position=None, tol_chord=None, initial_control_points=12)
    by_end = fit_toolpath(wavy, constraints=(DerivativeConstraint(-1, 2, d2), TangentConstraint(-50, (1, 0, 0))),
                          **kwargs)
    by_index = fit_toolpath(wavy, constraints=(DerivativeConstraint(79, 2, d2), TangentConstraint(30, (1, 0, 0))),
                            **kwargs)
    np.testing.assert_array_equal(by_end.tool_tip.control_points, by_index.tool_tip.control_points)
    with pytest.raises(InputError, match=r"constraint index -81 must be a point index in \[0, 79\] .*\[-80, -1\]"):
        fit_toolpath(wavy, constraints=(PositionConstraint(-81),), **kwargs)


def test_end_tangent_fixes_the_end_derivative_estimated_like_the_start(wavy):
    """C'(u_m) = the derivative at the last point of a least-squares cubic through the last 7
    points in their chord-length parameters (the start's estimate, Eq. 3.20-3.21, at the end),
    held through the tolerance loop; it follows the data's own end tangent."""
    result = fit_toolpath(wavy, tol_chord=None, tol_position=0.01, end_tangent=True)
    assert result.ok and result.report.iterations > 0
    chords = np.linalg.norm(np.diff(wavy, axis=0), axis=1)
    u = np.r_[0.0, np.cumsum(chords)] / chords.sum()
    expected = [np.polyval(np.polyder(np.polyfit(u[-7:], wavy[-7:, i], 3)), 1.0) for i in range(3)]
    end = result.tool_tip(np.array([1.0]), 1)[0]
    np.testing.assert_allclose(end, expected, rtol=1e-9, atol=1e-9)
    analytic = np.array([120.0, 56.0 * np.cos(7.0), -15.0 * np.sin(5.0)])      # d/dt of the data's curve
    angle = np.arccos(end @ analytic / np.linalg.norm(end) / np.linalg.norm(analytic))
    assert angle < 2e-3
    closed = np.vstack([wavy, wavy[:1]])
    with pytest.raises(InputError, match="end_tangent is for open paths"):
        fit_toolpath(closed, tol_chord=None, end_tangent=True)
    with pytest.raises(InputError, match="the end point's derivatives up to order 1 are already fixed"):
        fit_toolpath(wavy, tol_chord=None, end_tangent=True, constraints=(TangentConstraint(-1, (1, 0, 0)),))
    with pytest.raises(InputError, match="end_tangent = 1 must be True or False"):
        fit_toolpath(wavy, end_tangent=1)
