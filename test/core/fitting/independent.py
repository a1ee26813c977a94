"""An independent check of a fitted toolpath against its CL polyline: scipy's BSpline built from the
document's knots and control points (weights through homogeneous coordinates), dense sampling and
KD-trees; nothing of the fitter's own evaluation, projection or deviation code.

The rule checked (README, "The safety rule"): every point of the curve is within tol + h_k of the
polyline and every point of the polyline within tol + h_k of the curve, with h_k 1.25 times the
largest distance from chord k of the cubic through the four points around it in their chord-length
parameter (the quadratic through three at the ends of an open path), and 0 on a long span (4 times
the median chord and its shorter neighbour) and beside a turn of more than 45 deg; every data point within tol of the curve; the tool axis between the points within
tol_orientation + its own allowance of the program's, great-circle interpolated. Distances are measured to dense samples (an overestimate: the check can only be
stricter than the rule, by at most half a sample spacing, which it allows).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline
from scipy.spatial import cKDTree

CORNER = np.radians(45.0)
AXIS_JUMP = np.radians(10.0)


def scipy_curves(document):
    """(tool tip, tool-axis top or None) as callables u -> (N, 3), from the document's arrays."""
    t = np.asarray(document.knots, dtype=float)
    k = int(document.degree)
    w = None if document.weights is None else np.asarray(document.weights, dtype=float)

    def make(P):
        if P is None:
            return None
        P = np.asarray(P, dtype=float)
        if w is None:
            return BSpline(t, P, k)
        H = BSpline(t, np.column_stack([P * w[:, None], w]), k)
        return lambda u: (lambda h: h[:, :-1] / h[:, -1:])(H(u))

    return make(document.tool_tip), make(document.tool_axis_top)


def _menger(q, closed):
    n = q.shape[0]
    kappa = np.zeros(n)
    turn = np.zeros(n)
    idx = np.arange(n - 1) if closed else np.arange(1, n - 1)
    prev = q[(idx - 1) % (n - 1)] if closed else q[idx - 1]
    nxt = q[idx + 1]
    a, b = q[idx] - prev, nxt - q[idx]
    la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (la > 0) & (lb > 0)
    cos = np.where(ok, np.einsum("ij,ij->i", a, b) / np.where(ok, la * lb, 1.0), 1.0)
    ang = np.arccos(np.clip(cos, -1, 1))
    span = np.linalg.norm(nxt - prev, axis=1)
    kappa[idx] = np.where(span > 0, 2 * np.sin(ang) / np.where(span > 0, span, 1.0), 0.0)
    turn[idx] = ang
    if closed:
        kappa[-1], turn[-1] = kappa[0], turn[0]
    return kappa, turn


def _chords_around(c, closed):
    before = np.r_[c[-1] if closed else np.inf, c]
    after = np.r_[c, c[0] if closed else np.inf]
    return before, after


def _sagitta(q, closed):
    """Per span: the interpolating polynomial of its neighbourhood (solved as a Vandermonde system)
    against the chord, sampled at 1/16 steps."""
    m = q.shape[0] - 1
    c = np.linalg.norm(np.diff(q, axis=0), axis=1)
    out = np.zeros(m)
    for k in range(m):
        if closed:
            idx = [(k - 1) % m, k, k + 1, (k + 2) % m]
            t = [-c[(k - 1) % m], 0.0, c[k], c[k] + c[(k + 1) % m]]
        else:
            idx = [i for i in (k - 1, k, k + 1, k + 2) if 0 <= i <= m]
            t = np.r_[0.0, np.cumsum(c[idx[0]:idx[-1]])] - (c[k - 1] if k > 0 else 0.0)
        coef = np.linalg.solve(np.vander(np.asarray(t, float), len(t)), q[idx])
        tau = np.linspace(0, c[k], 17)[1:-1]
        P = np.vander(tau, len(t)) @ coef
        a, b = q[k], q[k + 1]
        f = np.clip((P - a) @ (b - a) / max((b - a) @ (b - a), 1e-300), 0, 1)
        out[k] = np.linalg.norm(P - a - f[:, None] * (b - a), axis=1).max()
    return out


def allowance(q, closed):
    """h_k per span (the rule in the module doc)."""
    _, turn = _menger(q, closed)
    c = np.linalg.norm(np.diff(q, axis=0), axis=1)
    before, after = _chords_around(c, closed)
    h = 1.25 * _sagitta(q, closed)
    left, right = before[:-1], after[1:]
    long = (c >= 4 * np.median(c)) & (c >= 4 * np.minimum(left, right)) if c.size >= 3 else np.zeros(c.size, bool)
    corner = turn > CORNER
    return np.where(corner[:-1] | corner[1:] | long, 0.0, h)


def _unit(v):
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def axis_allowance(O, closed):
    step = np.arccos(np.clip(np.einsum("ij,ij->i", O[:-1], O[1:]), -1, 1))
    k3, _ = _menger(O, closed)
    before, after = _chords_around(step, closed)
    geo = np.where(np.maximum(before, after) <= 4 * np.minimum(before, after), np.sqrt(np.maximum(k3 * k3 - 1, 0)), 0)
    return np.where(step > AXIS_JUMP, 0.0, step * step * np.maximum(geo[:-1], geo[1:]) / 8)


def _polyline_samples(q, spacing):
    c = np.linalg.norm(np.diff(q, axis=0), axis=1)
    n = np.maximum(np.ceil(c / spacing).astype(int), 1)
    span = np.repeat(np.arange(c.size), n)
    t = (np.arange(span.size) - np.repeat(np.cumsum(n) - n, n)) / n[span]
    return np.vstack([q[span] + t[:, None] * (q[span + 1] - q[span]), q[-1:]]), np.r_[span, c.size - 1], \
        np.r_[t, 1.0]


@dataclass
class Check:
    point_error: float          # max data point -> curve, mm
    curve_to_polyline: float    # max, mm
    polyline_to_curve: float    # max, mm
    worst_ratio: float          # max distance / (tol + h), both ways (<= 1: the rule holds)
    axis_ratio: float | None    # the tool axis' likewise
    axis_deviation: float | None


def check(document, q, O=None, *, tol, tol_orientation=None, closed=None, samples_per_mm=None):
    """Measure a fitted document against the CL points q (N, 3) and unit axes O (N, 3) or None."""
    tip, top = scipy_curves(document)
    q = np.asarray(q, dtype=float)
    if closed is None:
        closed = bool(np.linalg.norm(q[-1] - q[0]) <= 1e-6)
    h = allowance(q, closed)
    length = float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())
    step = tol / 5.0
    m = int(min(max(200_001, length / step * 2), 4_000_001)) if samples_per_mm is None else int(length * samples_per_mm)
    u = np.linspace(document.knots[0], document.knots[-1], m)
    C = tip(u)
    spacing_c = float(np.linalg.norm(np.diff(C, axis=0), axis=1).max())
    Y, seg, frac = _polyline_samples(q, step)
    slack = 0.5 * max(spacing_c, step)
    curve_tree, poly_tree = cKDTree(C), cKDTree(Y)
    point_error = float(curve_tree.query(q)[0].max())
    d_c, i_c = poly_tree.query(C)                       # curve -> polyline (nearest polyline sample)
    d_p, i_p = curve_tree.query(Y)                      # polyline -> curve
    allow_c = tol + h[seg[i_c]] + slack
    allow_p = tol + h[seg] + slack
    ratio = max(float((d_c / allow_c).max()), float((d_p / allow_p).max()))
    axis_ratio = axis_dev = None
    if top is not None and O is not None and tol_orientation is not None:
        O = _unit(np.asarray(O, dtype=float))
        hO = axis_allowance(O, closed)
        Oc = _unit(top(u) - C)
        ref = _slerp(O[seg], O[seg + 1], frac)          # the program's axis along the polyline
        a_c = np.arccos(np.clip(np.einsum("ij,ij->i", Oc, ref[i_c]), -1, 1))
        a_p = np.arccos(np.clip(np.einsum("ij,ij->i", Oc[i_p], ref), -1, 1))
        # the axis turns by up to (its curvature x the sample spacing) between a sample and its match
        turn_slack = 2 * slack * float(np.max(np.linalg.norm(np.diff(Oc, axis=0), axis=1)) / max(spacing_c, 1e-12))
        axis_ratio = max(float((a_c / (tol_orientation + hO[seg[i_c]] + turn_slack)).max()),
                         float((a_p / (tol_orientation + hO[seg] + turn_slack)).max()))
        axis_dev = float(max(a_c.max(), a_p.max()))
    return Check(point_error, float(d_c.max()), float(d_p.max()), ratio, axis_ratio, axis_dev)


def _slerp(a, b, t):
    omega = np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1, 1))[:, None]
    t = t[:, None]
    small = omega < 1e-9
    s = np.sin(np.where(small, 1.0, omega))
    v = np.where(small, (1 - t) * a + t * b, (np.sin((1 - t) * omega) * a + np.sin(t * omega) * b) / s)
    return _unit(v)
