"""Taylor interpolation with the knot-span check of Lei et al. (Sec. 4.2.1, last paragraph).

A plain Taylor step predicts u(k+1) from the derivatives at u(k) only, so a step that crosses a
knot extrapolates one polynomial piece into the next and can skip a feature confined to short
spans (the extreme knot distribution of Fig. 3.25). Here every prediction is checked against the
knot span of u(k):

* still inside the span: accepted;
* past its end knot u_{i+1}: the length l_i left from u(k) to u_{i+1} is computed accurately
  (Gauss-Legendre on |C'|, smooth inside one span), the residual ds* = ds - l_i is carried into
  the next span, and while ds* exceeds a whole span length l_{i+1} (pre-computed in the
  arc-length table, Sec. 3.5) that span is passed too, ds* -= l_{i+1}; the step then ends with a
  Taylor step of ds* from the knot that starts the span it lands in (or back from the knot that
  ends it, when that one is nearer in s).

If the accurate l_i exceeds ds (the plain prediction overshot a knot it does not reach) the step
is taken backwards from u_{i+1} by l_i - ds instead, which stays in span i.
"""
from __future__ import annotations

import math

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.interpolation.taylor import taylor_increment

__all__ = ["KnotSpanTaylorStepper"]

GAUSS_POINTS = 16
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(GAUSS_POINTS)


class KnotSpanTaylorStepper:
    """Per-step knot-span-safe Taylor interpolator: ``u = stepper.step(s_k)``.

    Parameters
    ----------
    curve : NurbsCurve
        Tool-tip (lower) spline C(u).
    arc_table : ArcLengthTable
        Supplies S, the span ends ``span_u`` (distinct knots) and the cumulative length at each
        ``span_s`` (the per-span lengths l_i of Sec. 3.5).
    order : 1 or 2
        Taylor order of the steps inside a span (Eq. 4.6 / 4.8).
    """

    __slots__ = ("_curve", "_order", "_knots", "_lengths", "_S", "_u0", "_um", "_last",
                 "u", "s", "span", "end_gap", "crossings", "fallbacks", "clamped_steps", "solves")

    def __init__(self, curve, arc_table, order: int = 2):
        if order not in (1, 2):
            raise InputError(f"Taylor order must be 1 or 2, got {order!r}")
        span_u = np.asarray(getattr(arc_table, "span_u", None), dtype=float)
        span_s = np.asarray(getattr(arc_table, "span_s", None), dtype=float)
        if span_u.ndim != 1 or span_u.shape != span_s.shape or span_u.size < 2:
            raise InputError("the knot-span Taylor method needs the arc-length table's knot-span lengths "
                             "(span_u, span_s); the toolpath has none")
        breaks = curve.breakpoints()
        if span_u.shape != breaks.shape or not np.allclose(span_u, breaks, rtol=0,
                                                           atol=1e-12 * max(1.0, abs(span_u[-1]))):
            raise InputError("the arc-length table's span ends are not this curve's distinct knots: it was "
                             "computed for another curve or without knot-span intervals (use_knots=False)")
        self._curve = curve
        self._order = order
        self._knots = tuple(float(v) for v in span_u)
        self._lengths = tuple(float(v) for v in np.diff(span_s))
        self._S = float(span_s[-1])
        self._u0, self._um = curve.domain
        self._last = span_u.size - 2
        self.reset()

    def reset(self) -> None:
        self.u, self.s, self.span = self._u0, 0.0, 0
        self.end_gap = 0.0
        self.crossings = 0          # steps that passed at least one knot
        self.solves = 0             # landings solved on the span's length instead of a Taylor step
        self.fallbacks = 0
        self.clamped_steps = 0

    def _taylor(self, u: float, ds: float) -> float:
        D = self._curve.derivatives(u, self._order)
        du, fell_back = taylor_increment(D[1], D[2] if self._order == 2 else None, ds)
        self.fallbacks += fell_back
        return u + du

    def _length(self, a: float, b: float) -> float:
        """Arc length from a to b inside one span: Gauss-Legendre on |C'| (smooth in a span)."""
        if b <= a:
            return 0.0
        half = 0.5 * (b - a)
        x = a + half * (_NODES + 1.0)
        speed = np.linalg.norm(self._curve.derivatives(x, 1)[1], axis=1)
        return float(half * (_WEIGHTS @ speed))

    def _advance(self, ds: float) -> float:
        i, u = self.span, self.u
        knots = self._knots
        predicted = self._taylor(u, ds)
        if predicted < knots[i + 1] or i == self._last:
            return predicted
        # The prediction left span i: carry the residual knot for knot (Lei et al.).
        self.crossings += 1
        residual = ds - self._length(u, knots[i + 1])
        if residual < 0.0:                      # the knot is not reached after all
            return min(self._taylor(knots[i + 1], residual), math.nextafter(knots[i + 1], -math.inf))
        i += 1
        while i < self._last and residual > self._lengths[i]:
            residual -= self._lengths[i]
            i += 1
        self.span = i
        # Land inside span i from whichever of its knots is nearer in s: a Taylor step is most
        # accurate when short. The table proves the landing point lies in span i; a Taylor
        # prediction outside it (a span of extreme parametric speed) is replaced by solving the
        # span's length equation instead.
        if residual <= 0.5 * self._lengths[i]:
            landed = self._taylor(knots[i], residual)
        else:
            landed = self._taylor(knots[i + 1], residual - self._lengths[i])
        if not knots[i] <= landed <= knots[i + 1]:
            self.solves += 1
            landed = self._solve_in_span(i, residual)
        return landed

    def _solve_in_span(self, i: int, target: float) -> float:
        """u in span i with length(knot_i -> u) = target: Newton on the length, kept in a bisection bracket."""
        lo, hi = self._knots[i], self._knots[i + 1]
        u = lo + (hi - lo) * min(max(target / self._lengths[i], 0.0), 1.0)
        for _ in range(50):
            value = self._length(lo, u) - target
            if value > 0.0:
                hi = u
            else:
                lo = u
            speed = float(np.linalg.norm(self._curve.derivatives(u, 1)[1]))
            step = u - value / speed if speed > 0.0 else 0.5 * (lo + hi)
            new = step if lo < step < hi else 0.5 * (lo + hi)
            if abs(new - u) <= 4.0 * math.ulp(u) or abs(value) <= 1e-12 * max(1.0, target):
                return new
            u = new
        return u

    def step(self, s: float) -> float:
        ds = s - self.s
        if ds == 0.0:
            return self.u
        if not math.isfinite(ds):
            raise InputError(f"displacement s = {s!r} mm is not finite")
        if ds < 0.0:
            raise InputError(f"the knot-span Taylor method moves forward only; s went back from {self.s!r} to {s!r} mm")
        predicted = self._advance(ds) if self.u < self._um else self._um
        if s >= self._S:
            self.end_gap = self._um - predicted
            self.u, self.s, self.span = self._um, self._S, self._last
            return self._um
        lo, hi = self._knots[self.span], self._knots[self.span + 1]
        if predicted >= self._um:
            self.clamped_steps += 1
        # Stay inside the span the step was computed in.
        predicted = min(max(predicted, lo), hi)
        self.u, self.s = predicted, s
        return predicted
