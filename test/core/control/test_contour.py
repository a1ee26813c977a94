"""Contour error (Eq. 4.95) against the exact distance to the path."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.control import contour_error, path_distance
from nurbs_cnc.core.errors import InputError


def circle(n=2000, radius=20.0):
    u = np.linspace(0.0, 2 * np.pi, n)
    return radius * np.column_stack([np.cos(u), np.sin(u)]), radius * np.column_stack([-np.sin(u), np.cos(u)]), u


def test_straight_line_is_exact():
    ref = np.column_stack([np.linspace(0, 10, 50), np.linspace(0, 5, 50)])
    normal = np.array([-1.0, 2.0]) / np.sqrt(5.0)          # left normal of direction (2, 1)
    act = ref - 0.03 * normal + 0.2 * np.array([2.0, 1.0]) / np.sqrt(5.0)   # lag along the path too
    np.testing.assert_allclose(contour_error(ref, act), 0.03, rtol=1e-12)


def test_circle_against_exact_distance():
    ref, vel, u = circle()
    rng = np.random.default_rng(1)
    e = rng.uniform(-0.05, 0.05, size=ref.shape)              # tracking errors up to 50 um
    act = ref - e
    eps = contour_error(ref, act, tangent=vel)
    dense, *_ = circle(200000)
    exact = path_distance(dense, act)
    # |eps_c| is the distance to the tangent line; the circle bends away by |E_t|^2 / (2 R)
    bound = np.sum(e * e, axis=1) / (2 * 20.0) + 1e-7
    assert np.all(np.abs(np.abs(eps) - exact) <= bound)
    radial = np.hypot(*act.T) - 20.0
    np.testing.assert_allclose(np.sign(eps[np.abs(radial) > 1e-3]), np.sign(radial[np.abs(radial) > 1e-3]))


def test_resting_samples_take_the_nearest_direction():
    ref = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 0.0]])
    act = ref + np.array([0.0, -0.1])
    np.testing.assert_allclose(contour_error(ref, act, tangent=np.array([[0, 0], [0, 0], [1, 0], [1, 0], [0, 0]])), 0.1)


def test_bad_shapes_are_rejected():
    with pytest.raises(InputError, match=r"actual has shape \(3, 2\), reference \(4, 2\)"):
        contour_error(np.zeros((4, 2)), np.zeros((3, 2)))
    with pytest.raises(InputError, match=r"tangent is zero everywhere"):
        contour_error(np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(InputError, match=r"reference\[1\] is not finite"):
        contour_error(np.array([[0, 0], [np.nan, 1]]), np.zeros((2, 2)))
