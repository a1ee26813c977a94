"""FeedCorrectionPolynomial evaluation, per-step evaluator and persistence (Eq. 4.10, 4.19-4.21)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.interpolation import FeedCorrectionPolynomial, fit_feed_correction


@pytest.fixture(scope="module")
def fcp(fan_toolpath):
    curve, table = fan_toolpath
    return fit_feed_correction(curve, table, 1e-10)


def test_vectorized_and_per_step_agree_bit_for_bit(fcp):
    rng = np.random.default_rng(3)
    S = fcp.length
    forward = np.sort(rng.uniform(0, S, 5000))
    ends = np.r_[0.0, fcp.s_breaks, S, np.nextafter(fcp.s_breaks, np.inf)[:-1], np.nextafter(fcp.s_breaks, 0)[1:]]
    for s in (forward, forward[::-1], rng.uniform(0, S, 3000), np.sort(np.clip(ends, 0, S))):
        stepper = fcp.stepper()
        per_step = np.array([stepper.step(x) for x in s.tolist()])
        assert np.array_equal(per_step, fcp(s))


def test_sorted_slices_and_gathered_coefficients_agree(fcp):
    s = np.sort(np.random.default_rng(8).uniform(0, fcp.length, 64 * fcp.n_segments + 10))
    order = np.random.default_rng(9).permutation(s.size)
    gathered = np.empty_like(s)
    gathered[order] = fcp(s[order])                          # unsorted: the per-point gather path
    assert np.array_equal(fcp(s), gathered)                  # sorted and long: the slice path


def test_segment_lookup_by_end_points(fcp):
    # Eq. 4.21: s belongs to the first segment whose end is >= s; a break to the segment it ends.
    breaks = fcp.s_breaks
    assert np.array_equal(fcp.segment_index(breaks[1:]), np.arange(fcp.n_segments))
    assert fcp.segment_index(0.0) == 0
    mid = 0.5 * (breaks[:-1] + breaks[1:])
    assert np.array_equal(fcp.segment_index(mid), np.arange(fcp.n_segments))
    stepper = fcp.stepper()
    for j, s in enumerate(mid):
        stepper.step(float(s))
        assert stepper.segment == j


def test_ends_are_exact_and_u_stays_in_the_domain(fcp, fan_toolpath):
    curve, table = fan_toolpath
    u0, um = curve.domain
    s = np.linspace(0, fcp.length, 200001)
    u = fcp(s)
    assert u[0] == u0 and u[-1] == um
    assert np.all(np.diff(u) > 0)                             # strictly increasing: no stall
    assert u.min() >= u0 and u.max() <= um
    stepper = fcp.stepper()
    assert stepper.step(fcp.length) == um and stepper.step(0.0) == u0
    # Rounding beyond the ends is clipped, further is an error naming the value.
    assert fcp(fcp.length * (1 + 1e-12)) == um
    with pytest.raises(DomainError, match=r"s\[1\] = .* outside"):
        fcp(np.array([0.0, fcp.length + 1.0]))
    with pytest.raises(DomainError, match="outside"):
        stepper.step(-1.0)
    with pytest.raises(InputError, match="NaN"):
        stepper.step(float("nan"))
    with pytest.raises(InputError, match="NaN"):
        fcp(np.array([1.0, np.nan]))


def test_matches_the_table_and_the_curve_slopes(fcp, fan_toolpath):
    curve, table = fan_toolpath
    assert np.abs(fcp(table.s) - table.u).max() < 1e-4        # sqrt(1e-10) * a few
    # Eq. 4.22: |C'(u_hat)| u_hat_s -> 1 when the polynomial tracks u(s).
    s = np.linspace(0, fcp.length, 20001)
    u, u_s, u_ss = fcp.evaluate(s, 2)
    speed = np.linalg.norm(curve(u, 1), axis=1)
    assert np.abs(speed * u_s - 1).max() < 5e-3


def test_derivatives_are_the_polynomials_own(fcp):
    s = np.linspace(0, fcp.length, 3001)[1:-1]
    u, u_s, u_ss = fcp.evaluate(s, 2)
    j = fcp.segment_index(s)
    dS = np.diff(fcp.s_breaks)[j]
    sigma = (s - fcp.s_breaks[j]) / dS
    for k in np.unique(j):
        m = j == k
        theta = fcp.coefficients[k]
        assert np.allclose(u_s[m], np.polyval(np.polyder(theta), sigma[m]) / dS[m], rtol=1e-10, atol=0)
        assert np.allclose(u_ss[m], np.polyval(np.polyder(theta, 2), sigma[m]) / dS[m] ** 2, rtol=1e-8,
                           atol=1e-12 * np.abs(u_ss).max())
    assert np.array_equal(fcp(s, 1), u_s) and np.array_equal(fcp(s, 2), u_ss)


def test_json_round_trip_is_exact(fcp):
    again = FeedCorrectionPolynomial.from_dict(json.loads(json.dumps(fcp.to_dict())))
    assert np.array_equal(again.coefficients, fcp.coefficients)
    assert np.array_equal(again.s_breaks, fcp.s_breaks) and np.array_equal(again.u_breaks, fcp.u_breaks)
    assert again.eps_mse == fcp.eps_mse and np.array_equal(again.mse, fcp.mse)
    s = np.linspace(0, fcp.length, 999)
    assert np.array_equal(again(s), fcp(s))


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("coefficients"), "lacks 'coefficients'"),
    (lambda d: d.update(order=5), "order must be 7"),
    (lambda d: d.update(version=2), "version 2 is not supported"),
    (lambda d: d.update(format="other"), "format"),
    (lambda d: d["s"].__setitem__(2, d["s"][1]), r"s_breaks\[2\]"),
    (lambda d: d["coefficients"].pop(), r"shape \(\d+, 8\)"),
    (lambda d: d["coefficients"][0].__setitem__(3, float("nan")), r"coefficients\[0, 3\]"),
    (lambda d: d.update(eps_mse=-1), "eps_mse"),
    (lambda d: d.update(mse=[1.0]), "mse must have shape"),
])
def test_bad_sections_are_named(fcp, change, message):
    data = json.loads(json.dumps(fcp.to_dict()))
    change(data)
    with pytest.raises(InputError, match=message):
        FeedCorrectionPolynomial.from_dict(data)
