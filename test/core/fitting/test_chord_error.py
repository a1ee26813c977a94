"""The quadrature chord error (Eq. 3.55-3.59) against scipy quad."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from nurbs_cnc.core.fitting.chord_error import chord_errors
from nurbs_cnc.core.fitting.objectives import chord_directions
from nurbs_cnc.core.geometry import NurbsCurve


def test_chord_errors_match_quad(rng):
    U = np.concatenate([np.zeros(4), [0.25, 0.5, 0.75], np.ones(4)])
    c = NurbsCurve(rng.normal(scale=10, size=(7, 3)), U, 3)
    u = np.concatenate([[0], np.sort(rng.uniform(0, 1, 18)), [1]])
    q = c(u) + rng.normal(scale=0.3, size=(20, 3))
    t = chord_directions(q)
    Q = chord_errors(c, q, u, eps=1e-12)

    def norm_error(x, k):
        a = c(x) - q[k]
        return np.linalg.norm(a - (a @ t[k]) * t[k])

    for k in range(19):
        ref = quad(norm_error, u[k], u[k + 1], args=(k,), epsabs=1e-13, limit=200)[0]
        assert Q[k] == pytest.approx(ref, rel=1e-7, abs=1e-12)


def test_zero_on_a_straight_line_and_with_repeated_parameters():
    U = np.concatenate([np.zeros(4), np.ones(4)])
    c = NurbsCurve(np.column_stack([np.linspace(0, 30, 4), np.zeros(4), np.zeros(4)]), U, 3)
    u = np.array([0, 0.2, 0.2, 0.7, 1.0])
    Q = chord_errors(c, c(u) + [0, 0, 0], u)
    assert Q.shape == (4,)
    assert np.allclose(Q, 0, atol=1e-14)
