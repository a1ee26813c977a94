"""The quadratic forms J_L, J_Q, J_K (Eq. 3.38, 3.61, 3.65) against direct evaluation with scipy."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from nurbs_cnc.core.fitting.objectives import chord_directions, chord_objective, jerk_objective, point_objective
from nurbs_cnc.core.fitting.parameters import chord_length_parameters
from nurbs_cnc.core.fitting.knot_vector import averaged_knot_vector
from nurbs_cnc.core.geometry import NurbsCurve


@pytest.fixture
def setup(rng, helix):
    q = helix(40) + rng.normal(scale=0.2, size=(40, 3))
    u = chord_length_parameters(q)
    p = 3
    U = averaged_knot_vector(u, 12, p)
    P = rng.normal(scale=10, size=(12, 3))
    return q, u, U, p, P


def _is_psd(H):
    w = np.linalg.eigvalsh(H.toarray())
    return w.min() >= -1e-9 * max(1.0, w.max())


def test_point_objective_value(setup):
    q, u, U, p, P = setup
    form = point_objective(U, p, u, q)
    direct = 0.5 * np.sum((q - NurbsCurve(P, U, p)(u)) ** 2)
    assert form.value(P) == pytest.approx(direct, rel=1e-10)
    assert _is_psd(form.hessian)


def test_chord_objective_value_against_quad(setup):
    # J_Q = 1/2 sum_k |(I - D_k) int_k (C(u) - q_k) du|^2, the integral by scipy quad per coordinate.
    q, u, U, p, P = setup
    c = NurbsCurve(P, U, p)
    t = chord_directions(q)
    total = 0.0
    for k in range(q.shape[0] - 1):
        v = np.array([quad(lambda x: c(x)[a] - q[k, a], u[k], u[k + 1], points=U[(U > u[k]) & (U < u[k + 1])],
                           epsabs=1e-13)[0] for a in range(3)])
        e = v - (v @ t[k]) * t[k]
        total += 0.5 * e @ e
    form = chord_objective(U, p, u, q)
    assert form.value(P) == pytest.approx(total, rel=1e-8)
    assert _is_psd(form.hessian)
    # The (I - D_k) coupling: off-diagonal x-y blocks are present for chords not along an axis.
    H = form.hessian.toarray()
    assert np.abs(H[0::3, 1::3]).max() > 0


def test_jerk_objective_value_against_quad(setup):
    q, u, U, p, P = setup
    c = NurbsCurve(P, U, p)
    breaks = np.unique(U)
    direct = sum(quad(lambda x: np.sum(c(x, nu=3) ** 2), a, b)[0] for a, b in zip(breaks[:-1], breaks[1:]))
    form = jerk_objective(U, p, 3)
    assert form.value(P) == pytest.approx(0.5 * direct, rel=1e-9)
    assert _is_psd(form.hessian)


def test_scaling_and_sum(setup):
    q, u, U, p, P = setup
    a, b = point_objective(U, p, u, q), jerk_objective(U, p, 3)
    assert (a.scaled(2.0) + b).value(P) == pytest.approx(2 * a.value(P) + b.value(P), rel=1e-12)
