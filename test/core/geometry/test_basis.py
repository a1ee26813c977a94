"""Basis design matrices, basis integrals and the jerk Gram matrix (Eq. 3.6-3.10, 3.60-3.65)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import BSpline

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry import basis_integral, design_matrix, distinct_knots, gram_matrix, validate_knots


@pytest.mark.parametrize("p", [1, 2, 3, 4, 5])
def test_design_matrix_matches_scipy_spline_derivatives(rng, random_curve, p):
    # Independent path: BSpline with identity coefficients differentiates by de Boor's algorithm.
    curve = random_curve(p, 1)
    U = curve.knots
    u = np.concatenate([rng.uniform(U[0], U[-1], 200), [U[0], U[-1]]])
    eye = BSpline(U, np.eye(U.size - p - 1), p)
    for nu in range(0, p + 2):
        Phi = design_matrix(U, p, u, nu=nu)
        assert Phi.shape == (u.size, U.size - p - 1)
        ref = eye(u, nu=nu) if nu <= p else np.zeros((u.size, U.size - p - 1))
        scale = max(1.0, np.abs(ref).max())
        np.testing.assert_allclose(Phi.toarray(), ref, atol=1e-10 * scale, rtol=0)
        assert np.diff(Phi.indptr).max() <= p + 1


def test_design_matrix_partition_of_unity_and_clamped_ends(random_curve):
    curve = random_curve(3, 1)
    U = curve.knots
    u = np.linspace(U[0], U[-1], 501)
    Phi = design_matrix(U, 3, u).toarray()
    np.testing.assert_allclose(Phi.sum(axis=1), 1.0, atol=1e-14)
    assert (Phi >= -1e-15).all()
    np.testing.assert_array_equal(Phi[0], np.eye(Phi.shape[1])[0])
    np.testing.assert_array_equal(Phi[-1], np.eye(Phi.shape[1])[-1])  # u = u_m included
    # Derivative rows sum to zero (derivative of the partition of unity).
    for nu in (1, 2, 3):
        np.testing.assert_allclose(design_matrix(U, 3, u, nu).sum(axis=1), 0.0, atol=1e-8)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # zero integrals
@pytest.mark.parametrize("p,nu", [(1, 0), (2, 0), (3, 0), (3, 1), (5, 0), (5, 3)])
def test_basis_integral_matches_quad(rng, random_curve, p, nu):
    curve = random_curve(p, 1, domain=(-0.5, 2.0))
    U = curve.knots
    breaks = distinct_knots(U)
    # Intervals that straddle several knots, touch knots, and are empty.
    a = np.array([U[0], breaks[1], 0.1, 0.3, 1.7, U[0], 0.9])
    b = np.array([U[-1], breaks[-2], 0.1, 1.9, U[-1], breaks[1], 1.2])
    K = basis_integral(U, p, a, b, nu=nu).toarray()
    eye = BSpline(U, np.eye(U.size - p - 1), p)
    for k in range(a.size):
        for i in range(K.shape[1]):
            ref = quad(lambda x: eye(x, nu=nu)[i], a[k], b[k], points=breaks, limit=200,
                       epsabs=1e-14)[0] if b[k] > a[k] else 0.0
            assert K[k, i] == pytest.approx(ref, abs=1e-12)


def test_basis_integral_area_identity(rng, random_curve):
    # int N_{i,p} over the domain = (u_{i+p+1} - u_i) / (p + 1); rows over a partition add up.
    p = 4
    U = random_curve(p, 1).knots
    cuts = np.sort(np.concatenate([[U[0], U[-1]], rng.uniform(U[0], U[-1], 37)]))
    K = basis_integral(U, p, cuts[:-1], cuts[1:])
    area = (U[p + 1:] - U[: U.size - p - 1]) / (p + 1)
    np.testing.assert_allclose(np.asarray(K.sum(axis=0)).ravel(), area, atol=1e-14)
    assert K.sum() == pytest.approx(U[-1] - U[0], abs=1e-13)


@pytest.mark.parametrize("p", [3, 4, 5])
def test_gram_matrix_matches_quad(rng, random_curve, p):
    curve = random_curve(p, 1, max_multiplicity=1)
    U = curve.knots
    K = gram_matrix(U, p, nu=3)
    n1 = U.size - p - 1
    assert K.shape == (n1, n1)
    Kd = K.toarray()
    np.testing.assert_array_equal(Kd, Kd.T)
    rows, cols = np.nonzero(Kd)
    assert np.abs(rows - cols).max() <= p  # banded
    eye = BSpline(U, np.eye(n1), p)
    breaks = distinct_knots(U)
    for i, j in [(0, 0), (1, 2), (n1 // 2, n1 // 2 + 1), (n1 - 1, n1 - 1), (0, n1 - 1)]:
        ref = quad(lambda x: eye(x, nu=3)[i] * eye(x, nu=3)[j], U[0], U[-1], points=breaks,
                   limit=400, epsabs=0, epsrel=1e-12)[0]
        assert Kd[i, j] == pytest.approx(ref, rel=1e-9, abs=1e-9 * np.abs(Kd).max())
    # P^T K P is the jerk objective J_k of Eq. 3.65 for a 1-D B-spline.
    c = rng.normal(size=n1)
    spline = BSpline(U, c, p)
    Jk = quad(lambda x: spline(x, nu=3) ** 2, U[0], U[-1], points=breaks, limit=400, epsrel=1e-12)[0]
    assert c @ Kd @ c == pytest.approx(Jk, rel=1e-9)


def test_gram_matrix_of_low_degree_is_zero():
    U = [0, 0, 0, 0.5, 1, 1, 1]
    assert gram_matrix(U, 2, nu=3).nnz == 0
    assert gram_matrix(U, 2, nu=3).shape == (4, 4)


def test_validate_knots_messages():
    with pytest.raises(InputError, match=r"non-decreasing: knots\[5\] = 0.2 < knots\[4\] = 0.6"):
        validate_knots([0, 0, 0, 0, 0.6, 0.2, 1, 1, 1, 1], 3)
    with pytest.raises(InputError, match=r"expected n \+ p \+ 2 = 10 for n \+ 1 = 6 control points"):
        validate_knots([0, 0, 0, 0, 0.5, 1, 1, 1, 1], 3, n_basis=6)
    with pytest.raises(InputError, match=r"not clamped at the start: knots\[0..3\].*knots\[3\] = 0.1"):
        validate_knots([0, 0, 0, 0.1, 0.5, 1, 1, 1, 1], 3)
    with pytest.raises(InputError, match=r"not clamped at the end.*knots\[5\] = 0.9"):
        validate_knots([0, 0, 0, 0, 0.5, 0.9, 1, 1, 1], 3)
    with pytest.raises(InputError, match=r"multiplicity > p = 2"):
        validate_knots([0, 0, 0, 0.5, 0.5, 0.5, 1, 1, 1], 2)
    with pytest.raises(InputError, match=r"start knot has multiplicity > p \+ 1"):
        validate_knots([0, 0, 0, 0, 1, 1, 1], 2)
    with pytest.raises(InputError, match=r"knots\[4\] = nan is not finite"):
        validate_knots([0, 0, 0, 0, np.nan, 1, 1, 1, 1], 3)
    with pytest.raises(InputError, match=r"empty domain"):
        validate_knots([1, 1, 1, 1, 1, 1], 2)
    with pytest.raises(InputError, match=r"degree must be >= 1, got 0"):
        validate_knots([0, 1], 0)
    with pytest.raises(InputError, match=r"degree must be an integer"):
        validate_knots([0, 0, 1, 1], 1.5)


def test_design_matrix_domain_and_order_errors():
    U = [0, 0, 0, 0.5, 1, 1, 1]
    with pytest.raises(DomainError, match=r"u\[1\] = 1.5 is outside the curve domain \[0.0, 1.0\]"):
        design_matrix(U, 2, [0.2, 1.5])
    with pytest.raises(InputError, match=r"u\[0\] = nan is not finite"):
        design_matrix(U, 2, [np.nan])
    with pytest.raises(InputError, match=r"nu must be an integer >= 0"):
        design_matrix(U, 2, [0.5], nu=-1)
    # Rounding slack beyond the ends is clipped, not an error.
    Phi = design_matrix(U, 2, [-1e-14, 1 + 1e-14]).toarray()
    np.testing.assert_array_equal(Phi[[0, 1], [0, -1]], [1.0, 1.0])
