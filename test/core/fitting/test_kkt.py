"""The sparse KKT solve (Eq. 3.44-3.46) against a dense solution and constraint satisfaction."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.linalg import null_space

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting.kkt import solve_kkt


def _problem(rng, n=30, m=60):
    A = rng.normal(size=(m, n))
    b = rng.normal(size=m)
    return sp.csr_array(A.T @ A), A.T @ b, A, b


def test_matches_null_space_solution(rng):
    H, g, A, b = _problem(rng)
    fixed = np.array([0, 5, 29])
    values = rng.normal(size=3)
    L = sp.csr_array(rng.normal(size=(4, 30)))
    xi = rng.normal(size=4)
    x, lam = solve_kkt(H, g, fixed, values, L, xi)
    assert np.allclose(x[fixed], values)
    np.testing.assert_allclose(L @ x, xi, atol=1e-10)
    # Independent: parametrize the feasible set x = x0 + N z and solve the reduced least squares.
    E = np.zeros((3, 30))
    E[np.arange(3), fixed] = 1
    C = np.vstack([E, L.toarray()])
    d = np.concatenate([values, xi])
    x0 = np.linalg.lstsq(C, d, rcond=None)[0]
    N = null_space(C)
    z = np.linalg.lstsq(A @ N, b - A @ x0, rcond=None)[0]
    np.testing.assert_allclose(x, x0 + N @ z, rtol=1e-8, atol=1e-10)
    assert lam.shape == (4,)


def test_unconstrained_is_the_normal_equations(rng):
    H, g, A, b = _problem(rng)
    x, lam = solve_kkt(H, g)
    np.testing.assert_allclose(x, np.linalg.lstsq(A, b, rcond=None)[0], rtol=1e-9)
    assert lam.size == 0


def test_dependent_constraints_are_reported(rng):
    H, g, _, _ = _problem(rng)
    row = rng.normal(size=30)
    L = sp.csr_array(np.vstack([row, 2 * row]))
    with pytest.raises(InputError, match="linearly dependent"):
        solve_kkt(H, g, None, None, L, np.array([1.0, 3.0]))


def test_undetermined_unknowns_are_reported():
    H = sp.csr_array(np.diag([1.0, 1.0, 0.0]))
    with pytest.raises(InputError, match="not determined by the data"):
        solve_kkt(H, np.ones(3))
