"""Feed correction polynomial fit (Sec. 4.2.2, Eq. 4.9-4.18)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from nurbs_cnc.core.errors import ConvergenceError, InputError
from nurbs_cnc.core.geometry.arclength import arc_length
from nurbs_cnc.core.interpolation import fit_feed_correction
from nurbs_cnc.core.interpolation.fcp_fit import MIN_SEGMENT_POINTS, boundary_slopes, constraint_matrix, fit_segment


def _kkt_direct(sigma, u, xi):
    """Eq. 4.16 exactly as printed: [[Phi^T Phi, L^T], [L, 0]] [theta; Lambda] = [Phi^T u; xi]."""
    Phi = np.vander(sigma, 8)
    L = constraint_matrix()
    K = np.block([[Phi.T @ Phi, L.T], [L, np.zeros((6, 6))]])
    return np.linalg.solve(K, np.concatenate([Phi.T @ u, xi]))[:8]


def test_constraint_matrix_is_eq_4_14():
    L = constraint_matrix()
    # Rows evaluate u, u_sigma, u_sigma_sigma of theta (highest power first) at 0 and 1.
    rng = np.random.default_rng(4)
    theta = rng.normal(size=8)
    d1, d2 = np.polyder(theta), np.polyder(theta, 2)
    expected = [np.polyval(theta, 0), np.polyval(d1, 0), np.polyval(d2, 0),
                np.polyval(theta, 1), np.polyval(d1, 1), np.polyval(d2, 1)]
    assert np.allclose(L @ theta, expected, rtol=0, atol=1e-12)
    assert L[4].tolist() == [7, 6, 5, 4, 3, 2, 1, 0] and L[5].tolist() == [42, 30, 20, 12, 6, 2, 0, 0]


def test_null_space_solution_equals_the_printed_kkt_system():
    rng = np.random.default_rng(11)
    sigma = np.sort(np.r_[0.0, rng.uniform(0, 1, 40), 1.0])
    u = 0.2 + 0.3 * sigma + 0.05 * np.sin(3 * sigma)
    xi = np.array([u[0], 0.31, -0.4, u[-1], 0.12, -0.2])
    theta, mse = fit_segment(sigma, u, xi)
    assert np.allclose(theta, _kkt_direct(sigma, u, xi), rtol=1e-7, atol=1e-9)
    assert np.allclose(constraint_matrix() @ theta, xi, rtol=0, atol=1e-13)
    assert math.isclose(mse, np.mean((u - np.polyval(theta, sigma)) ** 2), rel_tol=1e-12)


def test_arc_length_parameterized_line_needs_one_exact_segment(line_curve):
    curve = line_curve([0.0, 1.0])                       # C(u) = (3, 4) u: s = 5 u exactly
    table = arc_length(curve, 1e-12)
    fcp = fit_feed_correction(curve, table, 1e-20)
    assert fcp.n_segments == 1
    s = np.linspace(0, table.length, 101)
    assert np.abs(fcp(s) - s / 5.0).max() < 1e-15


def test_fit_against_the_exact_inverse_of_a_polynomial_parameterization(line_curve):
    h = [0.0, 1.0, -0.6, 0.9]                            # monotone on [0, 1]: h' = 1 - 1.2u + 2.7u^2 > 0
    curve = line_curve(h)
    table = arc_length(curve, 1e-12)
    fcp = fit_feed_correction(curve, table, 1e-12)
    s = np.linspace(0, table.length, 57)[1:-1]
    exact = np.array([brentq(lambda x: 5.0 * np.polyval(h[::-1], x) - si, 0, 1, xtol=1e-15) for si in s])
    err = fcp(s) - exact
    assert np.sqrt(np.mean(err**2)) < 1e-6             # sqrt(eps_MSE)
    assert np.all(fcp.mse < 1e-12)


def test_segments_meet_eps_join_with_c2_and_are_monotone(fan_toolpath):
    curve, table = fan_toolpath
    for eps in (1e-8, 1e-10, 1e-12):
        fcp = fit_feed_correction(curve, table, eps)
        # Eq. 4.17 recomputed from the table, segment by segment.
        j = fcp.segment_index(table.s)
        sq = (fcp(table.s) - table.u) ** 2
        for k in range(fcp.n_segments):
            assert sq[j == k].mean() < eps
        # End points are table points; both sides agree on u, u_s, u_ss (C2 in s).
        assert np.all(np.isin(fcp.s_breaks, table.s))
        inner = fcp.s_breaks[1:-1]
        left = _side_values(fcp, inner, 0)
        right = _side_values(fcp, inner, 1)
        scale = np.array([1.0, 1.0 / table.length, 1.0 / table.length**2])[:, None]
        assert np.abs((left - right) / scale).max() < 1e-7
        # Joint values match the curve's own u_s, u_ss (Eq. 4.13).
        u_s, u_ss = boundary_slopes(curve, fcp.u_breaks[1:-1])
        assert np.allclose(left[1], u_s, rtol=1e-8) and np.allclose(left[2], u_ss, rtol=1e-6, atol=1e-12)
        # Monotone (Eq. 4.18) on a dense grid of every segment.
        for k in range(fcp.n_segments):
            theta = fcp.coefficients[k]
            assert np.polyval(np.polyder(theta), np.linspace(0, 1, 2001)).min() > 0


def _side_values(fcp, s_joint, side):
    """u, u_s, u_ss of the segment left (side 0) or right (1) of each joint, at the joint."""
    out = np.empty((3, s_joint.size))
    for i, s in enumerate(s_joint):
        k = int(np.searchsorted(fcp.s_breaks, s)) - 1 + side
        theta = fcp.coefficients[k]
        dS = fcp.s_breaks[k + 1] - fcp.s_breaks[k]
        sigma = 1.0 - side
        out[:, i] = [np.polyval(theta, sigma), np.polyval(np.polyder(theta), sigma) / dS,
                     np.polyval(np.polyder(theta, 2), sigma) / dS**2]
    return out


def test_tighter_eps_gives_more_segments(fan_toolpath):
    curve, table = fan_toolpath
    counts = [fit_feed_correction(curve, table, eps).n_segments for eps in (1e-6, 1e-8, 1e-10, 1e-12)]
    assert counts == sorted(counts) and counts[-1] > counts[0]


def test_too_tight_eps_says_so_and_keeps_the_best(fan_toolpath):
    curve, table = fan_toolpath
    with pytest.raises(ConvergenceError, match=r"too tight for this \(u, s\) table \(Sec\. 4\.2\.2\)") as info:
        fit_feed_correction(curve, table, 1e-40)
    assert "tighter eps_S" in str(info.value)
    best = info.value.best
    assert best is not None and best.length == table.length and np.any(best.mse >= 1e-40)


def test_too_coarse_table_is_refused(line_curve):
    curve = line_curve([0.0, 1.0, 0.5], spans=2)
    table = arc_length(curve, 1.0)                          # Simpson is exact here: 2 spans -> 5 points
    assert table.u.size < MIN_SEGMENT_POINTS
    with pytest.raises(InputError, match="tighter eps_S"):
        fit_feed_correction(curve, table, 1e-12)


@pytest.mark.parametrize("eps", [0.0, -1e-12, float("nan"), float("inf"), True, "1e-12"])
def test_bad_eps_mse(fan_toolpath, eps):
    curve, table = fan_toolpath
    with pytest.raises(InputError, match="eps_mse"):
        fit_feed_correction(curve, table, eps)


def test_missing_or_foreign_table(fan_toolpath):
    curve, table = fan_toolpath
    with pytest.raises(InputError, match="arc-length table"):
        fit_feed_correction(curve, None, 1e-12)
    bad_u = type(table)(eps=table.eps, u=table.u * 0.5, s=table.s, span_u=table.span_u, span_s=table.span_s)
    with pytest.raises(InputError, match="another curve"):
        fit_feed_correction(curve, bad_u, 1e-12)


def test_non_increasing_table_is_refused(fan_toolpath):
    curve, table = fan_toolpath
    s = table.s.copy()
    s[5] = s[4]
    flat = type(table)(eps=table.eps, u=table.u, s=s, span_u=table.span_u, span_s=table.span_s)
    with pytest.raises(InputError, match=r"s\[5\]"):
        fit_feed_correction(curve, flat, 1e-12)
