"""The CL polyline a fit answers to: the chord allowance of every span, corners, and the interior
samples that keep a long straight span straight.

CAM output is a polyline: the controller that ran it as G1 moves would follow the chords. A smooth
curve through the points leaves the chords by their sagitta where the path is curved, so the fit is
held to the polyline with an allowance per span (the safety rule, :mod:`.deviation`)::

    dist(curve, polyline) <= tol_position + h_k             on every span k, both ways
    h_k = 1.25 max over (q_k, q_k+1) of dist(P(t), chord k)  the sagitta the data imply

with P the cubic through the four points q_k-1 .. q_k+2 in their chord-length parameter (the
quadratic through three at the ends of an open path): how far a smooth curve through the
neighbouring points leaves the chord between them (on a circle: its sagitta c^2 kappa / 8; on
uneven chords it does not give the long one the short one's turn). The 25 % cover what four points
cannot tell of the curve between them (measured on the fan's sparse half, where the true curve
leaves its chords by up to 1.1 times the cubic's estimate). A long span (below) gets none,
and at a corner (a turn above ``CORNER_ANGLE`` at one point) the spans on both sides get none
either: a smooth curve that rounds a corner is not the program. The tool axis gets the same rule on the unit sphere: the allowance is
the angle between the great-circle step and a small circle through the neighbouring axes.

Straight spans get interior samples on the chord: data for the fit, so that the curve does not
bulge where the points leave it free. A span is straight when the sagitta its neighbours imply is
below ``STRAIGHT`` x tol_position, or when it is long (``LONG_SPAN`` times the median chord and its
shorter neighbour: CAM output has such chords only on straight stretches, its chord tolerance put
no point between their ends). The samples are about the lower quartile of the chords apart.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CORNER_ANGLE", "AXIS_JUMP", "LONG_SPAN", "Polyline", "axis_allowance", "cl_polyline", "position_allowance",
           "slerp", "turning", "vector_angles"]

CORNER_ANGLE = np.radians(45.0)   # a turn at one point above this is a corner: no allowance beside it
AXIS_JUMP = np.radians(10.0)      # a tool-axis step above this is a reorientation: no allowance
LONG_SPAN = 4.0                   # chord / median chord (and / shorter neighbour) of a long span
STRAIGHT = 0.1                    # a span whose neighbours' sagitta is below this x tol is straight
SAMPLED_SPAN = 10.0               # ... and gets samples only when longer than this x tol
MAX_SPAN_SAMPLES = 32             # interior samples of one long span, at most (minus one)


def vector_angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles between rows of a and b (any dimension), rad; accurate near 0 and pi (Kahan)."""
    na = np.linalg.norm(a, axis=-1, keepdims=True)
    nb = np.linalg.norm(b, axis=-1, keepdims=True)
    x, y = a * nb, b * na
    return 2.0 * np.arctan2(np.linalg.norm(x - y, axis=-1), np.linalg.norm(x + y, axis=-1))


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Great-circle interpolation of unit vectors a -> b at fractions t, shape (N, 3)."""
    omega = vector_angles(a, b)[:, None]
    t = np.asarray(t, dtype=float)[:, None]
    small = omega < 1e-9
    s = np.sin(np.where(small, 1.0, omega))
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / s)
    wb = np.where(small, t, np.sin(t * omega) / s)
    v = wa * a + wb * b
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@dataclass(frozen=True, eq=False)
class Polyline:
    """The polyline of the CL points with its interior samples and allowances.

    Attributes
    ----------
    points : ndarray (N, d)
        The CL points and, on long spans, interior samples on the chord, in path order, mm.
    axes : ndarray (N, 3) or None
        Unit tool axes (great-circle interpolated on the samples).
    origin : ndarray (N,) of int
        The data point (index into the validated data) each row is, or -1 for an interior sample.
    allowance : ndarray (N - 1,)
        h_k of every span, mm.
    axis_allowance : ndarray (N - 1,) or None
        The tool axis' allowance per span, rad.
    corners : ndarray of int
        Rows that turn by more than CORNER_ANGLE (into ``points``).
    turn : ndarray (N,)
        Turning angle at each row, rad (0 at the ends of an open path).
    curvature : ndarray (N - 1,)
        Per span: the larger curvature of the circles through the data points at its ends, 1/mm.
    closed : bool
    """

    points: np.ndarray
    axes: np.ndarray | None
    origin: np.ndarray
    allowance: np.ndarray
    axis_allowance: np.ndarray | None
    corners: np.ndarray
    turn: np.ndarray
    curvature: np.ndarray
    closed: bool

    @property
    def n_spans(self) -> int:
        return self.points.shape[0] - 1

    @property
    def data_rows(self) -> np.ndarray:
        """Rows of the data points (not interior samples)."""
        return np.flatnonzero(self.origin >= 0)

    def arc_length(self) -> np.ndarray:
        """Polyline arc length at every row, mm, shape (N,)."""
        return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))))

    def data_point_of(self, row: int) -> int:
        """The nearest data point (index into the validated data) of a row."""
        rows = self.data_rows
        return int(self.origin[rows[np.argmin(np.abs(rows - row))]])


def turning(q: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Turning angle (N,) and curvature of the circle through the neighbours (N,) at every point."""
    n = q.shape[0]
    turn = np.zeros(n)
    kappa = np.zeros(n)
    if n < 3:
        return turn, kappa
    if closed:  # the last row repeats the first: the seam vertex sees q[-2] and q[1]
        before = np.vstack([q[-2:-1], q[:-2]])
        after = q[1:]
        mid = q[:-1]
    else:
        before, mid, after = q[:-2], q[1:-1], q[2:]
    a, b = mid - before, after - mid
    angle = vector_angles(a, b)
    span = np.linalg.norm(after - before, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(span > 0, 2.0 * np.sin(angle) / span, 0.0)
    k = np.where(angle > 0.5 * np.pi, 1.0 / np.maximum(0.5 * span, 1e-300), k)  # a hairpin: as tight as it gets
    if closed:
        turn[:-1], kappa[:-1] = angle, k
        turn[-1], kappa[-1] = angle[0], k[0]
    else:
        turn[1:-1], kappa[1:-1] = angle, k
    return turn, kappa


def _neighbour_chords(c: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    left = np.concatenate(([c[-1] if closed else np.inf], c[:-1]))
    right = np.concatenate((c[1:], [c[0] if closed else np.inf]))
    return left, right


def _even(c: np.ndarray, closed: bool) -> np.ndarray:
    """Per point (M + 1,): its two chords differ by at most LONG_SPAN times (ends of an open path: no)."""
    before = np.concatenate(([c[-1] if closed else np.inf], c))
    after = np.concatenate((c, [c[0] if closed else np.inf]))
    ratio = np.maximum(before, after) / np.maximum(np.minimum(before, after), 1e-300)
    return ratio <= LONG_SPAN


def _long(c: np.ndarray, closed: bool) -> np.ndarray:
    """Long spans: LONG_SPAN times the median chord and their shorter neighbour."""
    if c.size < 3:
        return np.zeros(c.size, dtype=bool)
    left, right = _neighbour_chords(c, closed)
    return (c >= LONG_SPAN * float(np.median(c))) & (c >= LONG_SPAN * np.minimum(left, right))


# Where the allowance's local cubic is evaluated on its chord (fractions of the chord parameter), and
# the margin on what it finds.
_SAGITTA_AT = np.linspace(0.0, 1.0, 17)[1:-1]
SAGITTA_MARGIN = 1.25


def _local_sagitta(q: np.ndarray, closed: bool) -> np.ndarray:
    """Per span: the largest distance from chord k of the cubic through q_k-1 .. q_k+2 (Lagrange, in
    the chord-length parameter) between q_k and q_k+1; the quadratic through three points on the
    first and last span of an open path."""
    m = q.shape[0] - 1
    c = np.linalg.norm(np.diff(q, axis=0), axis=1)
    k = np.arange(m)
    if closed:                            # rows 0 and m coincide: neighbours wrap past the seam
        prev, nxt = (k - 1) % m, (k + 2) % m
        use_prev = use_next = np.ones(m, dtype=bool)
        c_prev, c_next = c[(k - 1) % m], c[(k + 1) % m]
    else:
        prev, nxt = np.maximum(k - 1, 0), np.minimum(k + 2, m)
        use_prev, use_next = k > 0, k + 1 < m
        c_prev, c_next = c[np.maximum(k - 1, 0)], c[np.minimum(k + 1, m - 1)]
    nodes = [(-c_prev, q[prev], use_prev), (np.zeros(m), q[k], np.ones(m, bool)), (c, q[k + 1], np.ones(m, bool)),
             (c + c_next, q[nxt], use_next)]
    t = c[:, None] * _SAGITTA_AT[None, :]                                       # (m, s)
    P = np.zeros(t.shape + (q.shape[1],))
    for i, (ti, pi, ui) in enumerate(nodes):
        L = np.ones_like(t)
        for j, (tj, _, uj) in enumerate(nodes):
            if j != i:
                use = ui & uj
                factor = (t - tj[:, None]) / np.where(ti - tj == 0, 1.0, ti - tj)[:, None]
                L = np.where(use[:, None], L * factor, L)
        P += np.where(ui[:, None, None], L[:, :, None] * pi[:, None, :], 0.0)
    a, b = q[k], q[k + 1]
    ab = (b - a)[:, None, :]
    f = np.sum((P - a[:, None, :]) * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-300)
    off = P - a[:, None, :] - np.clip(f, 0, 1)[:, :, None] * ab
    return np.sqrt(np.einsum("ksd,ksd->ks", off, off)).max(axis=1)


def position_allowance(q: np.ndarray, closed: bool) -> np.ndarray:
    """h_k of every span of the CL points q (M + 1, d), mm: the safety rule's chord allowance."""
    turn, _ = turning(q, closed)
    c = np.linalg.norm(np.diff(q, axis=0), axis=1)
    corner = turn > CORNER_ANGLE
    h = SAGITTA_MARGIN * _local_sagitta(q, closed) if q.shape[0] >= 3 else np.zeros(c.size)
    return np.where(corner[:-1] | corner[1:] | _long(c, closed), 0.0, h)


def axis_allowance(O: np.ndarray, closed: bool) -> np.ndarray:
    """The tool axis' allowance of every span, rad, from unit axes O (M + 1, 3): the angle by which
    a small circle through the neighbouring axes leaves the great-circle step."""
    step = vector_angles(O[:-1], O[1:])
    _, k3 = turning(O, closed)  # the circle through three unit vectors; a great circle has k3 = 1
    geodesic = np.where(_even(step, closed), np.sqrt(np.maximum(k3 * k3 - 1.0, 0.0)), 0.0)
    return np.where(step > AXIS_JUMP, 0.0, step * step * np.maximum(geodesic[:-1], geodesic[1:]) / 8.0)


def _pieces(q: np.ndarray, closed: bool, tol: float) -> np.ndarray:
    """Pieces each span is cut into by interior samples (1: none), shape (M,)."""
    c = np.linalg.norm(np.diff(q, axis=0), axis=1)
    if c.size < 3:
        return np.ones(c.size, dtype=int)
    long = _long(c, closed)
    straight = position_allowance(q, closed) <= SAGITTA_MARGIN * STRAIGHT * tol
    spacing = np.maximum(float(np.quantile(c, 0.25)), c / MAX_SPAN_SAMPLES)
    pieces = np.ceil(c / spacing - 1e-9).astype(int)
    return np.where((long | straight) & (c >= 2.0 * spacing) & (c >= SAMPLED_SPAN * tol), pieces, 1)


def cl_polyline(q: np.ndarray, axes: np.ndarray | None, *, closed: bool, tol: float = 0.0,
                resample_long_spans: bool = True) -> Polyline:
    """The :class:`Polyline` of validated CL points q (M + 1, d) and unit axes (M + 1, 3) or None;
    ``tol`` is tol_position (what 'straight' is measured against)."""
    q = np.asarray(q, dtype=float)
    # The rule is stated on the data's own spans; a span's samples inherit its allowance (they only
    # add points the curve must pass, so the check is as strict or stricter).
    turn0, kappa0 = turning(q, closed)
    allowance0 = position_allowance(q, closed)
    axis0 = None if axes is None else axis_allowance(axes, closed)
    counts = _pieces(q, closed, tol) if resample_long_spans else np.ones(q.shape[0] - 1, dtype=int)
    # Row j of span k at fraction f: q_k + f (q_k+1 - q_k), f = i / counts_k.
    span = np.repeat(np.arange(counts.size), counts)
    frac = np.arange(span.size) - np.repeat(np.cumsum(counts) - counts, counts)
    frac = frac / counts[span]
    points = np.vstack([q[span] + frac[:, None] * (q[span + 1] - q[span]), q[-1:]])
    origin = np.where(frac == 0, span, -1)
    origin = np.concatenate([origin, [q.shape[0] - 1]])
    O = None
    if axes is not None:
        O = np.vstack([slerp(axes[span], axes[span + 1], frac), axes[-1:]])
    turn = np.zeros(points.shape[0])
    rows = np.flatnonzero(origin >= 0)
    turn[rows] = turn0
    return Polyline(points=points, axes=O, origin=origin, allowance=allowance0[span],
                    axis_allowance=None if axis0 is None else axis0[span], corners=rows[turn0 > CORNER_ANGLE],
                    turn=turn, curvature=np.maximum(kappa0[:-1], kappa0[1:])[span], closed=closed)
