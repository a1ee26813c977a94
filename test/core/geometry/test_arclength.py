"""Adaptive Simpson 3/8 arc length (Eq. 3.57-3.59, 3.71-3.72) against the thesis and scipy.quad."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from nurbs_cnc.core.errors import ConvergenceError, InputError
from nurbs_cnc.core.geometry import adaptive_simpson38, arc_length, parametric_speed

# seed_cases.yaml, extreme_knot_curve (Sec. 3.5, Fig. 3.25, Table 3.1).
TRUE_LENGTH = 247.1732
SPAN_S = [0, 49.9996, 51.9604, 75.9953, 111.6196, 135.5532, 171.1776, 195.2125, 197.1735, 247.1732]
TABLE_3_1 = [  # eps, with knot spans, one [0, 1] interval
    (1.0, 247.0847, 99.8895),
    (1e-1, 247.0829, 100.0399),
    (1e-2, 247.1751, 247.1741),
    (1e-3, 247.1739, 247.1732),
    (1e-4, 247.1733, 247.1732),
    (1e-5, 247.1732, 247.1732),
]
# The thesis prints 4 decimals; the method is the thesis' own (same intervals, same 1/10 test,
# same halving, S1 + S2 accepted), so every entry must agree to the printed rounding.
PRINTED = 0.5e-4 + 1e-9


def _quad_length(curve, a=None, b=None):
    u0, um = curve.domain
    a = u0 if a is None else a
    b = um if b is None else b
    speed = lambda x: float(np.linalg.norm(curve.derivatives(x, 1)[1]))  # noqa: E731
    edges = np.unique(np.concatenate(([a, b], curve.breakpoints())))
    edges = edges[(edges >= a) & (edges <= b)]
    return sum(quad(speed, lo, hi, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
               for lo, hi in zip(edges[:-1], edges[1:]))


def test_extreme_knot_length_and_span_table(extreme_knot_curve):
    table = arc_length(extreme_knot_curve, eps=1e-8)
    assert table.length == pytest.approx(TRUE_LENGTH, abs=1e-4)
    np.testing.assert_allclose(table.span_s, SPAN_S, atol=1e-4)
    np.testing.assert_array_equal(table.span_u, np.unique(extreme_knot_curve.knots))
    assert table.span_lengths.shape == (9,)
    assert table.evaluations > 0 and table.eps == 1e-8


@pytest.mark.parametrize("eps,with_knots,without_knots", TABLE_3_1)
def test_table_3_1(extreme_knot_curve, eps, with_knots, without_knots):
    assert arc_length(extreme_knot_curve, eps).length == pytest.approx(with_knots, abs=PRINTED)
    single = arc_length(extreme_knot_curve, eps, use_knots=False)
    assert single.length == pytest.approx(without_knots, abs=PRINTED)
    np.testing.assert_array_equal(single.span_u, [0.0, 1.0])


def test_without_knots_misses_the_fan_at_loose_eps(extreme_knot_curve):
    # Only the two 50 mm end lines are seen; the fan inside [0.40001, 0.40008] is skipped.
    for eps in (1.0, 0.1):
        assert abs(arc_length(extreme_knot_curve, eps, use_knots=False).length - 100.0) < 0.2
    assert arc_length(extreme_knot_curve, 1e-8, use_knots=False).length == pytest.approx(TRUE_LENGTH, abs=1e-4)


def test_extreme_knot_at_1e_12_agrees_with_quad(extreme_knot_curve):
    table = arc_length(extreme_knot_curve, eps=1e-12)
    assert table.length == pytest.approx(_quad_length(extreme_knot_curve), rel=1e-9)


@pytest.mark.parametrize("p,dim", [(2, 2), (3, 3), (5, 3), (4, 2)])
def test_random_curves_agree_with_quad(random_curve, p, dim):
    curve = random_curve(p, dim, max_multiplicity=max(p - 1, 1), domain=(0.5, 2.0))
    table = arc_length(curve, eps=1e-10)
    assert table.length == pytest.approx(_quad_length(curve), rel=1e-9)
    # Intermediate entries of the (u, s) table are partial arc lengths.
    for i in (1, len(table.u) // 3, len(table.u) // 2, len(table.u) - 2):
        assert table.s[i] == pytest.approx(_quad_length(curve, b=table.u[i]), rel=1e-9, abs=1e-9)


def test_table_is_increasing_and_holds_every_knot(extreme_knot_curve):
    table = arc_length(extreme_knot_curve, eps=1e-6)
    assert np.all(np.diff(table.u) > 0) and np.all(np.diff(table.s) >= 0)
    assert table.u[0] == 0.0 and table.u[-1] == 1.0 and table.s[0] == 0.0
    assert np.isin(np.unique(extreme_knot_curve.knots), table.u).all()
    np.testing.assert_array_equal(table.span_s, table.s[np.searchsorted(table.u, table.span_u)])


def test_parametric_speed_is_derivative_norm(extreme_knot_curve):
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(parametric_speed(extreme_knot_curve, u),
                               np.linalg.norm(extreme_knot_curve(u, 1), axis=1), rtol=1e-15)
    assert np.ndim(parametric_speed(extreme_knot_curve, 0.3)) == 0


def test_adaptive_simpson_analytic_cases():
    r = adaptive_simpson38(np.sin, 0.0, np.pi, 1e-12)
    assert r.value == pytest.approx(2.0, abs=1e-11)
    # Simpson 3/8 is exact for cubics: nothing is bisected, 7 evaluations.
    cubic = adaptive_simpson38(lambda x: 4 * x**3 - x + 2, -1.0, 2.0, 1e-14)
    assert cubic.value == pytest.approx(15 - 1.5 + 6, abs=1e-12)
    assert cubic.tiers == 0 and cubic.evaluations == 7
    # A peaked integrand is refined where it is peaked.
    peak = adaptive_simpson38(lambda x: 1 / (1e-4 + x**2), -1.0, 1.0, 1e-9)
    assert peak.value == pytest.approx(2 / 1e-2 * np.arctan(1 / 1e-2), rel=1e-10)
    widths = np.diff(peak.u)
    assert widths[np.argmin(np.abs(peak.u[:-1]))] < 1e-2 * widths.max()


def test_adaptive_simpson_span_aware_integrand():
    # A different integrand per breakpoint interval, discontinuous at the shared ends.
    breaks = [0.0, 0.3, 0.7, 1.0]
    r = adaptive_simpson38(lambda x, span: (span + 1.0) * np.ones_like(x), 0.0, 1.0, 1e-12,
                           breakpoints=breaks, pass_span=True)
    np.testing.assert_allclose(r.piece_values, [0.3, 0.8, 0.9], atol=1e-15)
    # Repeated breakpoints (zero-length chords) keep the caller's indexing.
    seen = set()

    def f(x, span):
        seen.update(span.tolist())
        return np.where(span == 2, 1.0, 0.0)

    r = adaptive_simpson38(f, 0.0, 1.0, 1e-12, breakpoints=[0.0, 0.3, 0.3, 0.7, 1.0], pass_span=True)
    assert seen == {0, 2, 3} and r.value == pytest.approx(0.4, abs=1e-15)


def test_one_vectorized_call_per_tier():
    calls = []

    def f(x):
        calls.append(x.size)
        return np.exp(np.sin(8 * x))

    r = adaptive_simpson38(f, 0.0, 3.0, 1e-10, breakpoints=np.linspace(0, 3, 7))
    assert len(calls) == r.tiers + 2  # the initial 4-point sweep, then one call per tier
    assert sum(calls) == r.evaluations


@pytest.mark.filterwarnings("ignore:divide by zero")
def test_adaptive_simpson_errors():
    with pytest.raises(InputError, match="eps must be finite and > 0"):
        adaptive_simpson38(np.sin, 0, 1, 0.0)
    with pytest.raises(InputError, match=r"a < b, got \[1.0, 1.0\]"):
        adaptive_simpson38(np.sin, 1, 1, 1e-6)
    with pytest.raises(InputError, match=r"not finite at u = 0.0"):
        adaptive_simpson38(lambda x: 1 / x, 0.0, 1.0, 1e-6)
    with pytest.raises(InputError, match="breakpoints must be increasing"):
        adaptive_simpson38(np.sin, 0, 1, 1e-6, breakpoints=[0.5, 0.2])
    with pytest.raises(ConvergenceError, match="after 3 tiers") as info:
        adaptive_simpson38(np.sqrt, 0.0, 1.0, 1e-14, max_tiers=2)
    assert info.value.best.value == pytest.approx(2 / 3, abs=1e-3)
