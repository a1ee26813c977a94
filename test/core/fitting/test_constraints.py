"""Optional user constraints (Eq. 3.42-3.46) hold in the fitted curve."""
from __future__ import annotations

import numpy as np
import pytest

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
