"""C^2 start and seam control points (Eq. 3.20-3.22) and the derivative estimate."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.fitting.parameters import chord_length_parameters
from nurbs_cnc.core.fitting.start_constraints import (EndConditions, end_control_points, estimate_end_derivatives,
                                                      start_control_points)
from nurbs_cnc.core.geometry import NurbsCurve


def _random_knots(rng, p, n_control):
    inner = np.sort(rng.uniform(0, 1, n_control - p - 1))
    return np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])


@pytest.mark.parametrize("p", [2, 3, 4, 5])
def test_start_points_reproduce_position_and_derivatives(rng, p):
    U = _random_knots(rng, p, p + 6)
    q0, d1, d2 = rng.normal(size=(3, 3)) * [1, 50, 500]
    head = start_control_points(U, p, q0, d1, d2)
    tail = end_control_points(U, p, q0 + 1, -d1, 2 * d2)
    P = rng.normal(size=(U.size - p - 1, 3))
    P[:3], P[-3:] = head, tail
    c = NurbsCurve(P, U, p)
    D0, D1 = c.derivatives(0.0, 2), c.derivatives(1.0, 2)
    np.testing.assert_allclose(D0, [q0, d1, d2], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(D1, [q0 + 1, -d1, 2 * d2], rtol=1e-10, atol=1e-9)


def test_lower_orders_fix_fewer_points(rng):
    U = _random_knots(rng, 3, 9)
    q0, d1, d2 = rng.normal(size=(3, 3))
    assert start_control_points(U, 3, q0, d1, d2, order=0).shape == (1, 3)
    one = start_control_points(U, 3, q0, d1, d2, order=1)
    P = rng.normal(size=(9, 3))
    P[:2] = one
    np.testing.assert_allclose(NurbsCurve(P, U, 3).derivatives(0.0, 1), [q0, d1], atol=1e-12)


def test_derivative_estimate_is_exact_for_cubic_data():
    # A cubic polynomial in the chord parameter: the least-squares cubic reproduces it.
    t = np.linspace(0, 1, 30) ** 1.2
    coef = np.array([[1, 2, 3], [10, -5, 2], [3, 4, -6], [7, 1, 2.0]])
    q = np.stack([sum(coef[j, i] * t**j for j in range(4)) for i in range(3)], axis=1)
    d1, d2 = estimate_end_derivatives(t, q)
    np.testing.assert_allclose(d1, coef[1], rtol=1e-9)
    np.testing.assert_allclose(d2, 2 * coef[2], rtol=1e-8)


def test_seam_estimate_is_central_on_a_circle():
    # Closed circle, parameter proportional to angle: C' = 2 pi R t, C'' = -(2 pi)^2 R n at the seam.
    theta = np.linspace(0, 2 * np.pi, 201)
    q = np.column_stack([10 * np.cos(theta), 10 * np.sin(theta), np.zeros_like(theta)])
    q[-1] = q[0]
    u = chord_length_parameters(q)
    d1, d2 = estimate_end_derivatives(u, q, closed=True)
    np.testing.assert_allclose(d1, [0, 2 * np.pi * 10, 0], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(d2, [-(2 * np.pi) ** 2 * 10, 0, 0], rtol=2e-3, atol=1e-3)
    ends = EndConditions.from_data(u, q, closed=True)
    assert ends.end_order == 2 and ends.n_fixed == 6
