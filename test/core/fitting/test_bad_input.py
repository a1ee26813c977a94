"""Every bad input of the issue gets its specific error, before any fitting."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting import (DerivativeConstraint, FitOptions, PositionConstraint, TangentConstraint,
                                    fit_toolpath)


def _line(n=30):
    t = np.linspace(0, 1, n)
    return np.column_stack([100 * t, 10 * np.sin(3 * t), np.zeros(n)])


def test_fewer_points_than_degree_plus_one():
    with pytest.raises(InputError, match="3 points are fewer than degree \\+ 1 = 4"):
        fit_toolpath(_line(3), degree=3)
    with pytest.raises(InputError, match="fewer than degree \\+ 1 = 6"):
        fit_toolpath(_line(5), degree=5)


@pytest.mark.parametrize("value,word", [(np.nan, "nan"), (np.inf, "inf")])
def test_nan_and_inf_positions_name_the_point(value, word):
    q = _line()
    q[7, 1] = value
    with pytest.raises(InputError, match=f"point 7 coordinate y = {word}"):
        fit_toolpath(q)


def test_duplicate_points_rejected_or_dropped():
    q = _line()
    q = np.insert(q, 11, q[10], axis=0)
    with pytest.raises(InputError, match="point 11 repeats point 10 .*--duplicates drop"):
        fit_toolpath(q, tol_chord=None)
    result = fit_toolpath(q, duplicates="drop", tol_chord=None)
    assert result.ok and result.report.dropped_points == (11,) and result.report.points == 30


def test_zero_and_nan_tool_axes():
    q = _line()
    O = np.tile([0.0, 0.0, 1.0], (30, 1))
    O[4] = 0.0
    with pytest.raises(InputError, match="tool axis of point 4 is zero"):
        fit_toolpath((q, O))
    O[4] = [0, np.nan, 1]
    with pytest.raises(InputError, match="tool axes: point 4 coordinate y = nan is not finite"):
        fit_toolpath((q, O))
    O[4] = [0, 0, 1]
    with pytest.raises(InputError, match="29 tool axes for 30 positions"):
        fit_toolpath((q, O[:-1]))


@pytest.mark.parametrize("name", ["tol_position", "tol_chord", "tol_orientation", "tool_axis_length"])
@pytest.mark.parametrize("value", [0.0, -1e-3, np.nan])
def test_non_positive_tolerances(name, value):
    with pytest.raises(InputError, match=f"{name} = .* must be"):
        FitOptions(**{name: value})


@pytest.mark.parametrize("kwargs,message", [
    (dict(degree=0), "degree = 0 is outside the accepted range \\[1, 9\\]"),
    (dict(degree=2.5), "degree must be an integer"),
    (dict(gamma=0.0), "gamma = 0.0 must be > 0"),
    (dict(beta=-1.0), "beta = -1.0 must be >= 0"),
    (dict(max_control_points=1), "max_control_points = 1 is outside"),
    (dict(duplicates="keep"), "duplicates = 'keep' must be 'reject' or 'drop'"),
    (dict(start_continuity=3), "start_continuity = 3 is outside the accepted range \\[0, 2\\]"),
])
def test_option_ranges(kwargs, message):
    with pytest.raises(InputError, match=message):
        FitOptions(**kwargs)


def test_unknown_override_and_caps():
    with pytest.raises(InputError, match="unknown fit option\\(s\\) \\['tolerance'\\]"):
        fit_toolpath(_line(), tolerance=1.0)
    with pytest.raises(InputError, match="max_control_points = 31 exceeds the 30 data points"):
        fit_toolpath(_line(), max_control_points=31)
    with pytest.raises(InputError, match="starts with 8 control points, above max_control_points = 6"):
        fit_toolpath(_line(), initial_control_points=8, max_control_points=6)


def test_closed_needs_matching_ends():
    with pytest.raises(InputError, match="closed = True but the last point is .* mm from the first"):
        fit_toolpath(_line(), closed=True)


def test_constraint_errors():
    with pytest.raises(InputError, match="index 30 must be a point index in \\[0, 29\\]"):
        fit_toolpath(_line(), constraints=(PositionConstraint(30),))
    with pytest.raises(InputError, match="the start point's derivatives up to order 2 are already fixed"):
        fit_toolpath(_line(), constraints=(TangentConstraint(0, (1, 0, 0)),), start_continuity=2)
    # The default fixes the start point only: a tangent there is the user's to set.
    assert fit_toolpath(_line(), constraints=(TangentConstraint(0, (1, 0.3, 0)),)).ok
    with pytest.raises(InputError, match="direction must be non-zero"):
        fit_toolpath(_line(), constraints=(TangentConstraint(5, (0, 0, 0)),))
    with pytest.raises(InputError, match="derivative order 3 must be 1 or 2"):
        fit_toolpath(_line(), constraints=(DerivativeConstraint(5, 3, (0, 0, 0)),))
