"""Natural (Eq. 4.3), Taylor (Eq. 4.6, 4.8) and knot-span Taylor (Sec. 4.2.1) on analytic cases."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from nurbs_cnc.core.geometry import NurbsCurve
from nurbs_cnc.core.geometry.arclength import arc_length
from nurbs_cnc.core.interpolation import KnotSpanTaylorStepper, NaturalInterpolation, TaylorStepper
from nurbs_cnc.core.interpolation.taylor import taylor_increment


@pytest.fixture
def quadratic_line():
    """x(u) = u^2 on [1, 2] (a Bezier curve with a clamped domain [1, 2]): s(u) = u^2 - 1, u(s) = sqrt(1 + s)."""
    return NurbsCurve([[1.0, 0.0], [2.0, 0.0], [4.0, 0.0]], [1, 1, 1, 2, 2, 2], 2)


def test_natural_is_eq_4_3_and_exact_on_an_arc_length_parameterization(line_curve):
    curve = line_curve([0.0, 1.0])                                   # s = 5 u
    table = arc_length(curve, 1e-12)
    natural = NaturalInterpolation(curve.domain, table.length)
    ds = np.full(1000, table.length / 1000)
    s = np.concatenate(([0.0], np.cumsum(ds)))
    s[-1] = table.length
    u = natural.parameters(s)
    # Eq. 4.3 summed: u(k) = u_0 + sum (u_m - u_0) / S ds(k).
    assert np.allclose(u, np.concatenate(([0.0], np.cumsum(ds / table.length))), rtol=0, atol=1e-12)
    assert u[-1] == 1.0 and np.abs(u - s / 5.0).max() < 1e-15
    stepper = natural.stepper()
    assert np.array_equal([stepper.step(x) for x in s.tolist()], u)


def test_taylor_steps_are_eq_4_6_and_4_8(quadratic_line):
    # One step from u = 1.5 by ds: Eq. 4.6 = ds / (2u); Eq. 4.8 adds -ds^2/2 (C'.C'') / |C'|^4 = -ds^2 / (8 u^3).
    D = quadratic_line.derivatives(1.5, 2)
    for ds in (1e-3, 0.1, 0.5):
        du1, _ = taylor_increment(D[1], None, ds)
        du2, _ = taylor_increment(D[1], D[2], ds)
        assert du1 == pytest.approx(ds / 3.0, rel=1e-14)
        assert du2 == pytest.approx(ds / 3.0 - ds**2 / (8 * 1.5**3), rel=1e-14)


def test_taylor_local_error_orders(quadratic_line):
    # The exact step from u is sqrt(u^2 + ds) - u: first order leaves O(ds^2), second order O(ds^3).
    u = 1.5
    errors = {1: [], 2: []}
    steps = [0.08, 0.04, 0.02, 0.01]
    for order in (1, 2):
        for ds in steps:
            stepper = TaylorStepper(quadratic_line, 3.0, order)
            stepper.u, stepper.s = u, u * u - 1.0
            got = stepper.step(u * u - 1.0 + ds)
            errors[order].append(abs(got - np.sqrt(u * u + ds)))
    ratios1 = np.array(errors[1][:-1]) / errors[1][1:]
    ratios2 = np.array(errors[2][:-1]) / errors[2][1:]
    assert np.allclose(ratios1, 4.0, rtol=0.05) and np.allclose(ratios2, 8.0, rtol=0.05)


def test_taylor_reaches_u_m_exactly_at_s_equal_S(quadratic_line):
    S = 3.0
    s = np.linspace(0, S, 31)
    for order in (1, 2):
        stepper = TaylorStepper(quadratic_line, S, order)
        u = np.array([stepper.step(x) for x in s.tolist()])
        assert u[-1] == 2.0 and np.all(u <= 2.0) and np.all(np.diff(u) > 0)
        # The gap it closed on the last step is the accumulated error, of the method's order.
        predicted = 2.0 - stepper.end_gap
        assert 0 < abs(stepper.end_gap) < (1e-2 if order == 1 else 1e-3)
        assert predicted != 2.0


def test_taylor_holds_at_u_m_when_it_runs_ahead(line_curve):
    # h(u) = u + u^2: u_ss < 0, so first-order Taylor overshoots and would pass u_m before s = S.
    curve = line_curve([0.0, 1.0, 1.0])
    S = 10.0
    s = np.array([0.0, 4.0, 8.0, 9.0, 10.0])                         # u: 0, 0.8, then 1.108 > u_m at s = 8
    stepper = TaylorStepper(curve, S, 1)
    u = np.array([stepper.step(x) for x in s.tolist()])
    assert stepper.clamped_steps >= 1 and u.max() == 1.0 and u[-1] == 1.0
    assert np.all(np.diff(u) >= 0)


def test_knot_span_taylor_keeps_displacement_through_an_extreme_knot_cluster():
    # Fig. 3.25: eight knots within 8e-5 of u carry ~147 mm of the 247 mm; a plain Taylor step
    # from the first long span jumps over all of them (Sec. 4.2.1, Lei et al.).
    from nurbs_cnc.examples import extreme_knot  # the geometry engineer's seed case

    curve = extreme_knot.curve()
    table = arc_length(curve, 1e-10)
    S = table.length
    s = np.linspace(0, S, 248)                                       # ~1 mm steps
    ds = s[1] - s[0]
    plain = TaylorStepper(curve, S, 2)
    safe = KnotSpanTaylorStepper(curve, table, 2)
    u_plain = np.array([plain.step(x) for x in s.tolist()])
    u_safe = np.array([safe.step(x) for x in s.tolist()])

    def travelled(u):
        speed = lambda x: np.linalg.norm(curve(x, 1))  # noqa: E731
        return np.array([quad(speed, a, b, limit=200, points=table.span_u[(table.span_u > a) & (table.span_u < b)])[0]
                         for a, b in zip(u[:-1], u[1:])])

    err_plain = np.abs(travelled(u_plain)[:-1] - ds)
    err_safe = np.abs(travelled(u_safe)[:-1] - ds)                  # the last step closes the end gap
    spans = np.searchsorted(table.span_u, u_safe[1:-1], side="right") - 1
    assert set(spans.tolist()) == set(range(table.span_u.size - 1))    # every span is visited
    assert safe.crossings >= 8 and u_safe[-1] == 1.0
    assert err_plain.max() > 100.0                                   # the cluster is skipped
    assert err_safe.max() < ds


def test_knot_span_taylor_needs_the_span_table(fan_toolpath):
    from nurbs_cnc.core.errors import InputError

    curve, table = fan_toolpath
    single = arc_length(curve, 1e-8, use_knots=False)
    with pytest.raises(InputError, match="distinct knots"):
        KnotSpanTaylorStepper(curve, single)
    with pytest.raises(InputError, match="knot-span lengths"):
        KnotSpanTaylorStepper(curve, object())
