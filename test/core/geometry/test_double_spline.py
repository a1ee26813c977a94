"""Double-spline toolpath: tool axis and orientation derivatives (Eq. 3.29-3.30, 4.50-4.51)."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry import DoubleSpline, NurbsCurve


def _toolpath(rng, p=5, n_ctrl=12, H=30.0, rational=False):
    U = np.concatenate([np.zeros(p + 1), np.sort(rng.uniform(0.05, 0.95, n_ctrl - p - 1)), np.ones(p + 1)])
    tip = rng.uniform(-50, 50, (n_ctrl, 3))
    axis = rng.normal(size=(n_ctrl, 3)) * 0.4 + [0, 0, 1]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    w = rng.uniform(0.5, 2, n_ctrl) if rational else None
    return DoubleSpline(NurbsCurve(tip, U, p, w), NurbsCurve(tip + H * axis, U, p, w))


def _d(f, u, h=1e-4):
    """4th-order central difference of an (N, 3)-valued function."""
    return (-f(u + 2 * h) + 8 * f(u + h) - 8 * f(u - h) + f(u - 2 * h)) / (12 * h)


@pytest.mark.parametrize("rational", [False, True])
def test_orientation_derivatives_match_finite_differences(rng, rational):
    ds = _toolpath(rng, rational=rational)
    u = np.linspace(0.02, 0.98, 97)
    # The stencil must not straddle a knot (the 5th derivative jumps there).
    u = u[np.min(np.abs(u[:, None] - ds.knots[None, :]), axis=1) > 3e-4]
    O = ds.orientation(u, 3)
    assert O.shape == (4, u.size, 3)
    np.testing.assert_allclose(np.linalg.norm(O[0], axis=1), 1.0, rtol=1e-14)
    for k in (1, 2, 3):
        fd = _d(lambda x: ds.orientation(x, k - 1)[k - 1], u)
        scale = np.abs(O[k]).max()
        np.testing.assert_allclose(O[k], fd, rtol=0, atol=1e-6 * scale, err_msg=f"O^({k})")
    # Unit length implies O.O' = 0 and O.O'' = -|O'|^2.
    dot = lambda a, b: np.einsum("ij,ij->i", a, b)  # noqa: E731
    np.testing.assert_allclose(dot(O[0], O[1]), 0, atol=1e-12 * np.abs(O[1]).max())
    np.testing.assert_allclose(dot(O[0], O[2]), -dot(O[1], O[1]), atol=1e-11 * np.abs(O[2]).max())


def test_printed_eq_4_51_second_derivative_has_a_sign_typo(rng):
    # As printed: O'' = TA''/|TA| - (TA |TA|'' - 2 TA' |TA|')/|TA|^2 + 2 TA |TA|'^2/|TA|^3.
    ds = _toolpath(rng)
    u = np.linspace(0.1, 0.9, 9)
    a = ds.tool_axis(u, 2)
    r = np.linalg.norm(a[0], axis=1)[:, None]
    r1 = np.einsum("ij,ij->i", a[0], a[1])[:, None] / r
    r2 = (np.einsum("ij,ij->i", a[1], a[1])[:, None] + np.einsum("ij,ij->i", a[0], a[2])[:, None] - r1**2) / r
    printed = a[2] / r - (a[0] * r2 - 2 * a[1] * r1) / r**2 + 2 * a[0] * r1**2 / r**3
    corrected = a[2] / r - (a[0] * r2 + 2 * a[1] * r1) / r**2 + 2 * a[0] * r1**2 / r**3
    ours = ds.orientation(u, 2)[2]
    np.testing.assert_allclose(ours, corrected, rtol=1e-10, atol=1e-12)
    assert np.abs(printed - ours).max() > 1e-3 * np.abs(ours).max()


def test_tool_axis_is_difference_of_the_splines(rng):
    ds = _toolpath(rng, rational=True)
    u = np.linspace(0, 1, 31)
    TA = ds.tool_axis(u, 3)
    np.testing.assert_allclose(TA, ds.tool_axis_top.derivatives(u, 3) - ds.tool_tip.derivatives(u, 3))
    np.testing.assert_allclose(ds.position(u, 2), ds.tool_tip(u, 2))
    assert ds.orientation(0.5, 1).shape == (2, 3)
    assert ds.domain == (0.0, 1.0) and ds.degree == 5 and ds.has_orientation


def test_three_axis_toolpath_has_no_orientation():
    tip = NurbsCurve([[0, 0], [1, 2], [3, 3]], [0, 0, 0, 1, 1, 1], 2)
    ds = DoubleSpline(tip)
    assert not ds.has_orientation
    np.testing.assert_allclose(ds.position(1.0), [3, 3])
    with pytest.raises(InputError, match="no tool_axis_top spline"):
        ds.orientation(0.5)


def test_construction_errors():
    U = [0, 0, 0, 0.5, 1, 1, 1]
    tip = NurbsCurve(np.zeros((4, 3)), U, 2)
    with pytest.raises(InputError, match=r"share the knot vector: knots\[3\] = 0.4 vs 0.5"):
        DoubleSpline(tip, NurbsCurve(np.ones((4, 3)), [0, 0, 0, 0.4, 1, 1, 1], 2))
    with pytest.raises(InputError, match="5 knots vs 7|knots vs"):
        DoubleSpline(tip, NurbsCurve(np.ones((3, 3)), [0, 0, 0, 1, 1, 1], 2))
    with pytest.raises(InputError, match="tool_axis_top has degree 1, tool_tip degree 2"):
        DoubleSpline(tip, NurbsCurve(np.ones((5, 3)), [0, 0, 0.25, 0.5, 0.75, 1, 1], 1))
    with pytest.raises(InputError, match="needs 3-D splines; tool_tip is 2-D"):
        DoubleSpline(NurbsCurve(np.zeros((4, 2)), U, 2), NurbsCurve(np.ones((4, 3)), U, 2))
    with pytest.raises(InputError, match="tool_tip must be a NurbsCurve"):
        DoubleSpline(np.zeros((4, 3)))
    with pytest.raises(InputError, match="order must be 0, 1, 2 or 3"):
        DoubleSpline(tip, NurbsCurve(np.ones((4, 3)), U, 2)).orientation(0.5, 4)


def test_degenerate_tool_axis_names_u():
    U = [0, 0, 0, 0.5, 1, 1, 1]
    tip = NurbsCurve([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], U, 2)
    top = NurbsCurve([[0, 0, 10], [1, 0, 10], [2, 0, 10], [3, 0, 0]], U, 2)  # meet at u = 1
    ds = DoubleSpline(tip, top)
    ds.orientation([0.0, 0.5])
    with pytest.raises(InputError, match=r"tool axis is degenerate at u = 1.0: \|TA\| = 0.0"):
        ds.orientation([0.2, 1.0])
