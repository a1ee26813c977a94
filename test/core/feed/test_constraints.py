"""Constraint curve (Eq. 4.55-4.70, 4.76-4.78) on analytic paths: a circle on the X-Y table, where
every limit has a closed form, and random axis derivatives for the per-axis inequalities."""
from __future__ import annotations

import math

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError, LimitError
from nurbs_cnc.core.feed import CONSTRAINTS, AxisLimits, ConstraintCurve, FeedLimits, drive_constraint_curve
from nurbs_cnc.core.feed.constraints import _cubic_root
from nurbs_cnc.core.machine import load_machine

XY = AxisLimits.from_machine(load_machine("xy_table"))          # Table 4.2
FAN = dict(V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)   # Sec. 4.7


def circle(R: float, n: int = 721):
    """Arc-length parameterized circle of radius R: s, Q_s, Q_ss, Q_sss, curvature."""
    s = np.linspace(0.0, 2 * np.pi * R, n)
    phi = s / R
    c, sn = np.cos(phi), np.sin(phi)
    return (s, np.column_stack([-sn, c]), np.column_stack([-c, -sn]) / R, np.column_stack([sn, -c]) / R**2,
            np.full(n, 1.0 / R))


def axis_usage(curve_feed, Q_s, Q_ss, Q_sss, axes, A, J):
    """Largest normalized axis velocity / acceleration / jerk bound at feed f, |s''| = A, |s'''| = J."""
    f = curve_feed[:, None]
    vel = np.abs(Q_s) * f / axes.velocity
    acc = (np.abs(Q_ss) * f**2 + np.abs(Q_s) * A) / axes.acceleration
    jerk = (np.abs(Q_sss) * f**3 + 3 * np.abs(Q_ss) * f * A + np.abs(Q_s) * J) / axes.jerk
    return vel.max(axis=1), acc.max(axis=1), jerk.max(axis=1)


@pytest.mark.parametrize("R", [0.4, 2.0, 25.0])
def test_circle_limits_match_closed_forms(R):
    s, Q_s, Q_ss, Q_sss, kappa = circle(R)
    limits = FeedLimits(**FAN)
    curve = drive_constraint_curve(s, Q_s, Q_ss, Q_sss, kappa, XY, limits)
    table = dict(zip(CONSTRAINTS, curve.limits))
    v, a, j = XY.velocity, XY.acceleration, XY.jerk
    A, J = limits.A_max, limits.J_max
    with np.errstate(divide="ignore"):
        np.testing.assert_allclose(table["velocity"], np.min(v / np.abs(Q_s), axis=1), rtol=1e-14)
        room = a - np.abs(Q_s) * A
        acc = np.sqrt(room / np.abs(Q_ss))                                          # Eq. 4.76 per axis
    np.testing.assert_allclose(table["acceleration"], acc.min(axis=1), rtol=1e-14)
    # Eq. 4.77: the real root of the cubic, per axis, against numpy's companion-matrix roots.
    for i in range(0, s.size, 45):
        roots = []
        for k in range(2):
            r = np.roots([abs(Q_sss[i, k]) / j[k], 0.0, 3 * abs(Q_ss[i, k]) * A / j[k], abs(Q_s[i, k]) * J / j[k] - 1])
            real = r[np.abs(r.imag) <= 1e-9 * np.abs(r).max()].real
            roots.append(real[real > 0].min())
        assert table["jerk"][i] == pytest.approx(min(roots), rel=1e-10)
    np.testing.assert_allclose(table["curvature"], limits.V_max * 2.0 / (1.0 / R + 2.0), rtol=1e-14)   # Eq. 4.69
    # Chord error: a chord of length f Ts in a circle of radius R has sagitta ER.
    chord = table["chord"] * limits.Ts
    if R > limits.chord_error:
        np.testing.assert_allclose(R - np.sqrt(R**2 - (chord / 2) ** 2), limits.chord_error, rtol=1e-6)
    np.testing.assert_array_equal(curve.nominal, np.min(curve.limits, axis=0))
    assert curve.scales[0] == 1.0
    np.testing.assert_array_equal(curve.ladder[0], curve.nominal)


def test_feed_halves_at_curvature_k_star():
    R = 0.5                                          # kappa = 2 1/mm = k*
    s, Q_s, Q_ss, Q_sss, kappa = circle(R)
    curve = drive_constraint_curve(s, Q_s, Q_ss, Q_sss, kappa, XY, FeedLimits(**FAN))
    assert curve.limits[CONSTRAINTS.index("curvature")] == pytest.approx(FAN["V_max"] / 2)


def random_path(rng, n=400, n_axes=5):
    scale = np.array([1.0, 1.0, 3.0, 0.02, 0.02])[:n_axes]
    return (np.linspace(0, 100, n), rng.normal(size=(n, n_axes)) * scale, rng.normal(size=(n, n_axes)) * scale * 0.1,
            rng.normal(size=(n, n_axes)) * scale * 0.01, np.abs(rng.normal(size=n)) * 0.1)


def test_every_ladder_row_keeps_every_drive_within_limits():
    """At f = ladder[k], |s''| = scale A_max, |s'''| = scale J_max, no axis exceeds a limit; the
    binding axis sits on it; cruise is the scale-0 row; smaller scales never allow less feed."""
    rng = np.random.default_rng(3)
    axes = AxisLimits.from_machine(load_machine("five_axis_trt"))        # Table 4.4
    s, Q_s, Q_ss, Q_sss, kappa = random_path(rng)
    limits = FeedLimits(V_max=1e4, A_max=1000.0, J_max=1e4)
    curve = drive_constraint_curve(s, Q_s, Q_ss, Q_sss, kappa, axes, limits)
    assert np.all(np.diff(curve.ladder, axis=0) >= 0)
    np.testing.assert_array_equal(curve.ladder[-1], curve.feed)
    assert curve.scales[-1] == 0.0
    for k, scale in enumerate(curve.scales):
        f = curve.ladder[k]
        ok = f > 0
        usage = axis_usage(f, Q_s, Q_ss, Q_sss, axes, scale * limits.A_max, scale * limits.J_max)
        worst = np.max(usage, axis=0)
        assert worst[ok].max() <= 1 + 1e-9
        binding = f < limits.V_max
        np.testing.assert_allclose(worst[ok & binding], 1.0, rtol=1e-9)
    # This path asks more than the drives can give at the full scale somewhere.
    assert np.any(curve.nominal == 0.0) and curve.summary()["nominal_infeasible_share"] > 0


def test_cubic_root_against_numpy():
    rng = np.random.default_rng(11)
    c3, c1 = 10.0 ** rng.uniform(-12, 2, 300), 10.0 ** rng.uniform(-8, 3, 300)
    c0 = -(10.0 ** rng.uniform(-3, 0, 300))
    c3[:10] = 0.0
    c1[10:20] = 0.0
    roots = _cubic_root(c3, c1, c0)
    np.testing.assert_allclose(c3 * roots**3 + c1 * roots + c0, 0.0, atol=1e-12)
    for i in range(20, 300, 17):
        r = np.roots([c3[i], 0.0, c1[i], c0[i]])
        real = r[np.abs(r.imag) <= 1e-7 * np.abs(r).max()].real
        assert roots[i] == pytest.approx(real[real > 0].max(), rel=1e-9)


def test_active_constraints_and_summary():
    """A slow straight diagonal is velocity bound; its curved part at high curvature is chord bound."""
    n = 200
    s = np.linspace(0.0, 50.0, n)
    Q_s = np.tile([math.sqrt(0.5), math.sqrt(0.5)], (n, 1))
    zeros = np.zeros((n, 2))
    kappa = np.where(s > 40.0, 5.0, 0.0)
    axes = AxisLimits(("x", "y"), velocity=np.array([50.0, 100.0]), acceleration=np.array([1e4, 1e4]),
                      jerk=np.array([1e6, 1e6]), units=("mm", "mm"))
    curve = drive_constraint_curve(s, Q_s, zeros, zeros, kappa, axes, FeedLimits(300.0, 1000.0, 1e4, chord_error=1e-3))
    straight, curved = s < 40.0, s > 40.0
    assert np.all(curve.active[straight] == CONSTRAINTS.index("velocity"))
    assert np.all(curve.active_axis["velocity"][straight] == 0)           # x binds: 50 mm/s / cos 45
    np.testing.assert_allclose(curve.feed[straight], 50.0 / math.sqrt(0.5))
    assert np.all(curve.active[curved] == CONSTRAINTS.index("chord"))
    summary = curve.summary()
    assert sum(summary["active_share"].values()) == pytest.approx(1.0)
    assert summary["active_share"]["velocity"] == pytest.approx(0.8, abs=0.01)
    assert summary["active_axis_share"]["velocity"] == {"x": pytest.approx(summary["active_share"]["velocity"])}


@pytest.mark.parametrize("field,value,axis", [("A_max", 9900.0, "x"), ("J_max", 2.0e5, "x")])
def test_tangential_limit_above_a_linear_axis_limit(field, value, axis):
    s, Q_s, Q_ss, Q_sss, kappa = circle(10.0)
    limits = FeedLimits(**{**FAN, field: value})
    with pytest.raises(LimitError, match=rf"{field}.*axis '{axis}'"):
        drive_constraint_curve(s, Q_s, Q_ss, Q_sss, kappa, XY, limits)


@pytest.mark.parametrize("kwargs,word", [
    (dict(V_max=0.0), "V_max"), (dict(A_max=float("nan")), "A_max"), (dict(J_max=-1.0), "J_max"),
    (dict(chord_error=0.0), "chord_error"), (dict(Ts=float("inf")), "Ts"), (dict(k_star=-2.0), "k_star"),
    (dict(scales=(0.5, 1.0)), "decrease"), (dict(scales=(1.5,)), r"\[0, 1\]"), (dict(scales=()), "empty"),
    (dict(scales=(0.0,)), "> 0"),
])
def test_bad_feed_limits(kwargs, word):
    with pytest.raises(InputError, match=word):
        FeedLimits(**{**FAN, **kwargs})


def test_bad_arrays_name_the_item():
    s, Q_s, Q_ss, Q_sss, kappa = circle(10.0, n=50)
    limits = FeedLimits(**FAN)
    bad = Q_ss.copy()
    bad[7, 1] = np.nan
    with pytest.raises(InputError, match=r"Q_ss\[7, 1\]"):
        drive_constraint_curve(s, Q_s, bad, Q_sss, kappa, XY, limits)
    with pytest.raises(InputError, match=r"Q_s must have shape \(N=50, n_axes=2\)"):
        drive_constraint_curve(s, Q_s[:, :1], Q_ss, Q_sss, kappa, XY, limits)
    neg = kappa.copy()
    neg[3] = -1.0
    with pytest.raises(InputError, match=r"curvature\[3\]"):
        drive_constraint_curve(s, Q_s, Q_ss, Q_sss, neg, XY, limits)
    s_bad = s.copy()
    s_bad[5] = s_bad[4]
    with pytest.raises(InputError, match=r"s\[5\]"):
        drive_constraint_curve(s_bad, Q_s, Q_ss, Q_sss, kappa, XY, limits)
    with pytest.raises(InputError, match="velocity limit of axis 'y'"):
        AxisLimits(("x", "y"), np.array([1.0, 0.0]), np.ones(2), np.ones(2))


def test_bad_direct_curves():
    s = np.linspace(0, 10, 11)
    with pytest.raises(InputError, match=r"s = 4 mm \(index 4\)"):
        ConstraintCurve.from_feed(s, np.where(s == 4, 0.0, 10.0), 100.0, 1000.0)
    with pytest.raises(InputError, match="start at 0"):
        ConstraintCurve.from_feed(s + 1, np.full(11, 10.0), 100.0, 1000.0)
    with pytest.raises(InputError, match="A_max"):
        ConstraintCurve.from_feed(s, np.full(11, 10.0), float("nan"), 1000.0)
    with pytest.raises(InputError, match="infinite|finite"):
        ConstraintCurve.from_feed(s, np.full(11, np.inf), 100.0, 1000.0)
