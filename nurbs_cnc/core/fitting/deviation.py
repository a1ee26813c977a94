"""The safety check of a fit: the curve against the CL polyline between the points, both ways.

Point errors (Eq. 3.53) only look at the data points; a curve can meet them and still leave the
program between two points (a loop, a bulge over a long span, a control point far off the part).
This module measures, for every span k of the polyline (:mod:`.polyline`):

* curve -> polyline: the curve between the parameters of q_k and q_k+1, sampled densely, against
  the segments k - 1, k, k + 1 (the nearest part of the program there);
* polyline -> curve: points of segment k against the sampled curve over span k and its neighbouring
  samples;
* the tool axis likewise: the curve's O(u) (Eq. 3.54 between the points) against the program's
  axis, great-circle interpolated along the segment, at the matched places, both ways.

Each distance is normalized by its allowance, ``tol_position + h_k`` (``tol_orientation +
h_theta_k`` for the axis); a span's violation is its largest ratio. The fit is safe when every
ratio is <= 1 and no curve sample leaves the data's bounding box grown by ``tol_position +
max h``. Samples per span: enough that the curve's sagitta between two of them, at the data's
curvature there, stays below 1 % of the tolerance (at least one, three on spans longer than
``LONG_CHORD`` tolerances, at most ``MAX_SAMPLES``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.fitting.polyline import Polyline, slerp, vector_angles
from nurbs_cnc.core.geometry import NurbsCurve

__all__ = ["Deviation", "MAX_SAMPLES", "polyline_deviation"]

MAX_SAMPLES = 64         # curve samples per span, at most
LONG_CHORD = 25.0        # spans longer than this x tol_position get at least 3 samples (else 1)
SAMPLE_SAGITTA = 0.01    # of tol_position: the curve's sagitta between two samples
_PAIR_CHUNK = 1_000_000  # point-segment pairs evaluated at once (memory bound)


@dataclass(frozen=True, eq=False)
class Deviation:
    """What :func:`polyline_deviation` measured.

    Attributes
    ----------
    span_violation : ndarray (N - 1,)
        Largest normalized deviation per span (<= 1: within its allowance).
    span_worst_u : ndarray (N - 1,)
        The curve parameter where each span's largest ratio sits (where a node helps).
    span_worst_kind : ndarray (N - 1,) of int
        0: position, 1: tool axis.
    curve_to_polyline, polyline_to_curve : float
        Largest distances, mm, either way.
    axis_deviation : float or None
        Largest angle between the curve's and the program's tool axis between the points, rad.
    out_of_bounds : float
        How far the curve leaves the data's bounding box grown by the allowance, mm (0: inside).
    out_of_bounds_u : float
        Where (curve parameter).
    """

    span_violation: np.ndarray
    span_worst_u: np.ndarray
    span_worst_kind: np.ndarray
    curve_to_polyline: float
    polyline_to_curve: float
    axis_deviation: float | None
    out_of_bounds: float
    out_of_bounds_u: float

    @property
    def violation(self) -> float:
        return float(self.span_violation.max()) if self.span_violation.size else 0.0


def _segment_distance(x, a, b):
    """Distance of points x to segments a-b (row-wise) and the foot fractions t in [0, 1]."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(L2 > 0, np.einsum("ij,ij->i", x - a, ab) / L2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    r = x - a - t[:, None] * ab
    return np.sqrt(np.einsum("ij,ij->i", r, r)), t


def _sample_counts(poly: Polyline, tol: float) -> np.ndarray:
    c = np.linalg.norm(np.diff(poly.points, axis=0), axis=1)
    k = poly.curvature
    with np.errstate(divide="ignore"):
        step = np.where(k > 0, np.sqrt(8.0 * SAMPLE_SAGITTA * tol / np.maximum(k, 1e-300)), np.inf)
    low = np.where(c > LONG_CHORD * tol, 3, 1)
    return np.clip(np.ceil(c / step), low, MAX_SAMPLES).astype(int)


def _neighbours(n_spans: int, closed: bool) -> np.ndarray:
    """Spans k - 1, k, k + 1 of every span, (n_spans, 3); -1 where there is none."""
    k = np.arange(n_spans)
    out = np.stack([k - 1, k, k + 1], axis=1)
    if closed:
        return out % n_spans
    return np.where((out >= 0) & (out < n_spans), out, -1)


def _axes(lower, upper, u):
    v = upper(u) - lower(u)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _curve_to_polyline(poly, X, Oc, span, tol, tol_o, allowance, axis_allowance):
    """Normalized position and axis deviation of curve samples X (in spans ``span``), raw values too."""
    q = poly.points
    nb = _neighbours(poly.n_spans, poly.closed)[span]                       # (S, 3)
    best = np.full(X.shape[0], np.inf)
    dist = np.full(X.shape[0], np.inf)
    seg = np.zeros(X.shape[0], dtype=int)
    frac = np.zeros(X.shape[0])
    for col in range(3):
        j = nb[:, col]
        ok = j >= 0
        jj = np.where(ok, j, 0)
        d, t = _segment_distance(X, q[jj], q[jj + 1])
        ratio = np.where(ok, d / (tol + allowance[jj]), np.inf)
        better = ratio < best
        best = np.where(better, ratio, best)
        dist = np.where(better, d, dist)
        seg = np.where(better, jj, seg)
        frac = np.where(better, t, frac)
    angle = axis_ratio = None
    if Oc is not None:
        ref = slerp(poly.axes[seg], poly.axes[seg + 1], frac)
        angle = vector_angles(Oc, ref)
        axis_ratio = angle / (tol_o + axis_allowance[seg])
    return best, dist, axis_ratio, angle


def _polyline_to_curve(poly, P, Uc, Oc, counts, tol, tol_o, allowance, axis_allowance):
    """Normalized deviation of points on each segment from the sampled curve of spans k-1..k+1.

    ``P`` (Np, d), ``Uc`` (Np,), ``Oc``: the curve samples in path order, span k's block starting
    at C(u_k). Returns per polyline sample: ratio, distance, axis ratio, angle, span, curve u.
    """
    q = poly.points
    n = poly.n_spans
    start = np.concatenate(([0], np.cumsum(counts + 1)))       # index of C(u_k) in P
    # Polyline samples: counts_k interior points of segment k.
    span = np.repeat(np.arange(n), counts)
    i = np.arange(span.size) - np.repeat(np.cumsum(counts) - counts, counts) + 1
    t = i / (counts[span] + 1.0)
    Y = q[span] + t[:, None] * (q[span + 1] - q[span])
    # Curve segments of the window: span k's and one on either side (not across the seam of a closed
    # path: a narrower window only makes the check stricter).
    lo = np.maximum(start[:-1] - 1, 0)
    hi = np.minimum(start[1:] + 1, start[-1])
    width = (hi - lo)[span]
    ratio = np.full(Y.shape[0], np.inf)
    dist = np.full(Y.shape[0], np.inf)
    where = np.zeros(Y.shape[0], dtype=int)
    tau = np.zeros(Y.shape[0])
    per = max(1, _PAIR_CHUNK // max(int(width.max(initial=1)), 1))
    for a in range(0, Y.shape[0], per):
        b = min(a + per, Y.shape[0])
        w = width[a:b]
        owner = np.repeat(np.arange(a, b), w)
        segment = lo[span[a:b]].repeat(w) + (np.arange(owner.size) - np.repeat(np.cumsum(w) - w, w))
        d, f = _segment_distance(Y[owner], P[segment], P[segment + 1])
        first = np.cumsum(w) - w
        low = np.minimum.reduceat(d, first)
        at = np.flatnonzero(d == np.repeat(low, w))
        block = np.searchsorted(first, at, side="right") - 1
        pick = at[np.unique(block, return_index=True)[1]]
        dist[a:b] = low
        where[a:b] = segment[pick]
        tau[a:b] = f[pick]
    ratio = dist / (tol + allowance[span])
    u = Uc[where] + tau * (Uc[where + 1] - Uc[where])
    axis_ratio = angle = None
    if Oc is not None:
        O = (1.0 - tau)[:, None] * Oc[where] + tau[:, None] * Oc[where + 1]
        O /= np.linalg.norm(O, axis=1, keepdims=True)
        angle = vector_angles(O, slerp(poly.axes[span], poly.axes[span + 1], t))
        axis_ratio = angle / (tol_o + axis_allowance[span])
    return ratio, dist, axis_ratio, angle, span, u


def polyline_deviation(lower: NurbsCurve, upper: NurbsCurve | None, u: np.ndarray, poly: Polyline,
                       tol_position: float, tol_orientation: float | None = None) -> Deviation:
    """Measure the curve pair against the polyline (see the module doc).

    Parameters
    ----------
    lower, upper : the tool-tip spline and the tool-axis spline (None for 3-axis data).
    u : ndarray (N,)
        The parameters of the polyline's rows on the curve (foot points, non-decreasing).
    poly : Polyline
    tol_position : float, mm; tol_orientation : float, rad, or None (axis not checked).
    """
    counts = _sample_counts(poly, tol_position)
    n = poly.n_spans
    span_c = np.repeat(np.arange(n), counts + 1)                # with the span's start C(u_k)
    j = np.arange(span_c.size) - np.repeat(np.cumsum(counts + 1) - (counts + 1), counts + 1)
    du = (u[1:] - u[:-1])[span_c]
    Uc = np.concatenate([u[span_c] + du * (j / (counts[span_c] + 1.0)), u[-1:]])
    P = lower(Uc)
    check_axis = upper is not None and poly.axes is not None and tol_orientation is not None
    Oc = _axes(lower, upper, Uc) if check_axis else None
    inner = np.concatenate([j > 0, [False]])                   # the samples between the points
    allowance = poly.allowance
    axis_allowance = poly.axis_allowance if check_axis else None
    r1, d1, a1, g1 = _curve_to_polyline(poly, P[inner], None if Oc is None else Oc[inner], span_c[j > 0],
                                        tol_position, tol_orientation, allowance, axis_allowance)
    r2, d2, a2, g2, span_p, u_p = _polyline_to_curve(poly, P, Uc, Oc, counts, tol_position, tol_orientation,
                                                     allowance, axis_allowance)
    spans = np.concatenate([span_c[j > 0], span_p])
    ratios = [np.concatenate([r1, r2])]
    kinds = [np.zeros(spans.size, dtype=int)]
    places = np.concatenate([Uc[inner], u_p])
    if check_axis:
        ratios.append(np.concatenate([a1, a2]))
        kinds.append(np.ones(spans.size, dtype=int))
    ratio = np.concatenate(ratios)
    kind = np.concatenate(kinds)
    spans_all = np.tile(spans, len(ratios))
    places_all = np.tile(places, len(ratios))
    order = np.lexsort((-ratio, spans_all))                     # per span, worst first
    first = np.unique(spans_all[order], return_index=True)[1]
    top = order[first]
    span_violation = np.zeros(n)
    span_worst_u = 0.5 * (u[:-1] + u[1:])
    span_worst_kind = np.zeros(n, dtype=int)
    span_violation[spans_all[top]] = ratio[top]
    span_worst_u[spans_all[top]] = places_all[top]
    span_worst_kind[spans_all[top]] = kind[top]
    excess, excess_u = _out_of_bounds(poly, P, Uc, tol_position)
    return Deviation(span_violation=span_violation, span_worst_u=span_worst_u, span_worst_kind=span_worst_kind,
                     curve_to_polyline=float(d1.max(initial=0.0)), polyline_to_curve=float(d2.max(initial=0.0)),
                     axis_deviation=None if not check_axis else float(max(g1.max(initial=0.0), g2.max(initial=0.0))),
                     out_of_bounds=excess, out_of_bounds_u=excess_u)


def _out_of_bounds(poly: Polyline, P: np.ndarray, Uc: np.ndarray, tol: float) -> tuple[float, float]:
    grow = tol + float(poly.allowance.max(initial=0.0))
    low = poly.points.min(axis=0) - grow
    high = poly.points.max(axis=0) + grow
    excess = np.maximum(low - P, P - high).max(axis=1)
    k = int(np.argmax(excess))
    return max(float(excess[k]), 0.0), float(Uc[k])
