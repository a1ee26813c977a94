"""Analytic derivatives of the axis positions, in u (Eq. 4.46-4.54) and in s (Eq. 4.44-4.45).

Oracles: (1) truncated Taylor arithmetic on the analytic curves (exact to rounding, shares no code
with the model), (2) 11-point central finite differences of the model's *positions only*.

FD tolerances: the stencil is exact for polynomials of degree 10, so truncation is O(h^10),
O(h^9), O(h^8) for orders 1-3; rounding is ~ eps_Q * sum|w| / h^k with eps_Q ~ 1e-14 * |Q| (IK
rounding, measured). At the steps below the measured errors are below 1e-10, 1e-9, 1e-7 of each
derivative's largest value on the path; a wrong or missing term of a derivative formula (such as
the mixed A-C terms that Eq. 4.54 omits) is an O(1) relative error, so the tolerances rtol_k below
separate the two by several decades.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, special

from nurbs_cnc.core.kinematics import TableTiltingAC, parameter_rates, reparametrize, to_arc_length

NODES = np.arange(-5, 6)
STEP_U = {1: 0.01, 2: 0.02, 3: 0.02}
RTOL_FD = {1: 1e-9, 2: 1e-8, 3: 1e-6}


def fd_u(case, kin, branch, order, oracle):
    """FD in u of the IK positions (one inverse() call per stencil offset, each a proper path)."""
    h = STEP_U[order]
    Q = np.array([kin.inverse(*case.at(case.u + j * h), branch=branch, check_strokes=False).Q for j in NODES])
    Q[:, :, 4] = np.unwrap(Q[:, :, 4], axis=0)
    return np.einsum("j,jnq->nq", oracle.fd_weights(NODES, order), Q) / h ** order


def scale(values):
    return np.abs(values).max(axis=0) + 1e-300


@pytest.mark.parametrize("name", ["spiral", "winding"])
def test_u_derivatives_match_finite_differences(request, oracle, name):
    case = request.getfixturevalue(name)
    kin = TableTiltingAC(case.machine)
    res = kin.inverse_derivatives(*case.derivs(), branch=case.branch)
    branch = "positive" if res.branch[0] > 0 else "negative"
    assert np.all(res.branch == res.branch[0])
    assert np.abs(res.derivatives[0] - kin.inverse(*case.at(case.u), branch=case.branch).Q).max() < 1e-12
    for k in (1, 2, 3):
        err = np.abs(fd_u(case, kin, branch, k, oracle) - res.derivatives[k]) / scale(res.derivatives[k])
        assert err.max() < RTOL_FD[k], (k, err.max(axis=0))


def test_spiral_u_derivatives_match_taylor_arithmetic(spiral, oracle):
    tip, O, A, C = oracle.spiral_jets(spiral.u)
    expected = oracle.expected_axes(tip, A, C, {})
    res = TableTiltingAC(spiral.machine).inverse_derivatives(oracle.vec_derivs(tip), oracle.vec_derivs(O),
                                                             branch="negative")
    assert np.abs(res.derivatives - expected).max(axis=1).max() < 1e-12 * scale(expected.reshape(-1, 5)).max()
    assert np.abs(res.derivatives[:, :, 3:] - expected[:, :, 3:]).max() < 1e-14


def test_winding_u_derivatives_match_taylor_arithmetic_with_offsets(winding, oracle):
    """Non-zero offsets, C over two turns. Oracle jets: A = arccos(O_k) (Eq. 4.33, positive branch),
    C' = (O_i' O_j - O_i O_j') / (O_i^2 + O_j^2) (Eq. 4.49) Taylor-expanded for the higher orders,
    and x, y, z by Eq. 4.42 in Taylor arithmetic."""
    kin = TableTiltingAC(winding.machine)
    res = kin.inverse_derivatives(*winding.derivs())
    assert np.all(res.branch == 1)
    tip, O = oracle.winding_jets(winding.u)
    A = oracle.arccos(O[2])
    assert np.abs(res.derivatives[:, :, 3] - A.derivatives()).max() < 1e-12

    def derivative(jet):  # coefficients of f' from those of f; the last one is beyond the truncation
        return oracle.Jet(np.vstack([jet.t[1:] * np.arange(1, 4)[:, None], np.zeros_like(jet.t[:1])]))

    Oi, Oj = O[0], O[1]
    c_rate = (derivative(Oi) * Oj - Oi * derivative(Oj)) / (Oi * Oi + Oj * Oj)
    c_rows = c_rate.derivatives()[:3]  # 1st to 3rd derivative of C (the 4th row is truncated)
    assert np.abs(res.derivatives[1:, :, 4] - c_rows).max() < 1e-11
    C = oracle.Jet(np.vstack([res.Q[:, 4], c_rows / np.array([1.0, 2.0, 6.0])[:, None]]))
    expected = oracle.expected_axes(tip, A, C, winding.machine.offsets)
    assert np.abs(res.derivatives[:, :, :3] - expected[:, :, :3]).max() < 1e-10


def test_thesis_a_derivatives_eq_4_47_with_the_third_order_typo_fixed(winding):
    """Away from the pole the tangent-frame A derivatives equal Eq. 4.47-4.48; the printed third-order
    line (3 theta'' O_k'' without O_k') does not."""
    res = TableTiltingAC(winding.machine).inverse_derivatives(*winding.derivs(), branch="positive")
    _, Od = winding.derivs()
    Ok, Ok1, Ok2, Ok3 = Od[:, :, 2]
    w = 1 - Ok ** 2
    d1, d2, d3 = -w ** -0.5, -Ok * w ** -1.5, -1 / w ** 1.5 - 3 * Ok ** 2 / w ** 2.5  # Eq. 4.48
    a1 = d1 * Ok1
    a2 = d2 * Ok1 ** 2 + d1 * Ok2
    a3_fixed = d3 * Ok1 ** 3 + 3 * d2 * Ok1 * Ok2 + d1 * Ok3
    a3_printed = d3 * Ok1 ** 3 + 3 * d2 * Ok2 + d1 * Ok3
    A = res.derivatives[:, :, 3]
    assert np.abs(A[1] - a1).max() < 1e-12 and np.abs(A[2] - a2).max() < 1e-12
    assert np.abs(A[3] - a3_fixed).max() < 1e-11
    assert np.abs(A[3] - a3_printed).max() > 1e-2


def test_s_derivatives_match_finite_differences_in_arc_length(winding, oracle):
    """u(s) by Newton on a 30-point Gauss-Legendre arc length (checked against scipy.integrate.quad),
    then FD in s of u(s) and of the IK positions Q(u(s)); h = 0.4 mm (|C'| ~ 20-50 mm/u)."""
    kin = TableTiltingAC(winding.machine)
    case = type(winding)(machine=winding.machine, u=np.linspace(0.5, 5.5, 7), jets=winding.jets, branch="positive")
    Cd, Od = case.derivs()
    res = kin.inverse_derivatives(Cd, Od, branch="positive")
    rates = parameter_rates(Cd)
    Q_s = to_arc_length(res.derivatives, Cd)

    x, wq = special.roots_legendre(30)

    def speed(u):
        return np.linalg.norm(oracle.vec_derivs(oracle.winding_jets(np.ravel(u))[0])[1], axis=1).reshape(np.shape(u))

    def arc(u0, u1):
        mid, half = (u0 + u1) / 2, (u1 - u0) / 2
        return half * (speed(mid[:, None] + half[:, None] * x) @ wq)

    ref = integrate.quad(lambda t: speed(np.array([t]))[0], 0.5, 0.6, epsabs=1e-13, epsrel=1e-13)[0]
    assert arc(np.array([0.5]), np.array([0.6]))[0] == pytest.approx(ref, rel=1e-13)

    def u_at(ds):
        u = case.u + ds / speed(case.u)
        for _ in range(8):
            u = u - (arc(case.u, u) - ds) / speed(u)
        return u

    h = 0.4
    U = np.array([u_at(np.full(case.u.shape, j * h)) for j in NODES])
    Q = np.array([kin.inverse(*case.at(U[j]), branch="positive").Q for j in range(NODES.size)])
    Q[:, :, 4] = np.unwrap(Q[:, :, 4], axis=0)
    for k, rtol in ((1, 1e-10), (2, 1e-9), (3, 1e-6)):
        w = oracle.fd_weights(NODES, k)
        assert np.abs(w @ U / h ** k - rates[k - 1]).max() < rtol * np.abs(rates[k - 1]).max()
        fd = np.einsum("j,jnq->nq", w, Q) / h ** k
        assert (np.abs(fd - Q_s[k]) / scale(Q_s[k])).max() < rtol


def test_parameter_rates_equal_inverse_function_derivatives(winding):
    """u(s) is the inverse of s(u): u_s = 1/s', u_ss = -s''/s'^3, u_sss = (3 s''^2 - s' s''')/s'^5."""
    Cd, _ = winding.derivs()
    C1, C2, C3 = Cd[1], Cd[2], Cd[3]
    s1 = np.linalg.norm(C1, axis=1)
    s2 = np.einsum("ni,ni->n", C1, C2) / s1
    s3 = (np.einsum("ni,ni->n", C2, C2) + np.einsum("ni,ni->n", C1, C3)) / s1 - s2 ** 2 / s1
    expected = np.stack([1 / s1, -s2 / s1 ** 3, (3 * s2 ** 2 - s1 * s3) / s1 ** 5])
    assert np.allclose(parameter_rates(Cd), expected, rtol=1e-13, atol=0)


def test_reparametrize_is_the_time_chain_rule_too():
    """Eq. 4.43 on Q(t) = sin(s(t)) with s = t^2 + t: compare with the closed-form time derivatives."""
    t = np.linspace(0.1, 2.0, 7)
    s, sd, sdd, sddd = t ** 2 + t, 2 * t + 1, np.full_like(t, 2.0), np.zeros_like(t)
    Qs = np.stack([np.sin(s), np.cos(s), -np.sin(s), -np.cos(s)])[:, :, None]
    out = reparametrize(Qs, np.stack([sd, sdd, sddd]))
    expected = np.stack([np.sin(s), np.cos(s) * sd, -np.sin(s) * sd ** 2 + np.cos(s) * sdd,
                         -np.cos(s) * sd ** 3 - 3 * np.sin(s) * sd * sdd])
    assert np.allclose(out[:, :, 0], expected, rtol=0, atol=1e-14)
