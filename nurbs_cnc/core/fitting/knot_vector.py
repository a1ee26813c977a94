"""The initial knot vector of the global approximation (thesis Eq. 3.33-3.35, after Piegl & Tiller).

Interior knots are averages of the data parameters chosen so that every knot span holds data
(``d = (M + 1) / (n - p + 1) >= 1`` points per span), which keeps ``Phi^T Phi`` of Eq. 3.46
non-singular.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["initial_control_point_count", "averaged_knot_vector", "adaptive_knot_vector", "every_span_holds_data"]


def initial_control_point_count(n_points: int) -> int:
    """``n + 1`` with ``n = floor((M + 1) / 20)`` (Sec. 3.4.1: 5 % of the data points).

    The thesis reports 16 control points for 300 points and 31 for 613, i.e. n = floor((M+1)/20)
    and n + 1 control points.
    """
    return int(n_points) // 20 + 1


def averaged_knot_vector(u_bar: np.ndarray, n_control: int, degree: int) -> np.ndarray:
    """Clamped knot vector for ``n_control = n + 1`` control points (Eq. 3.33-3.35).

    Parameters
    ----------
    u_bar : ndarray, shape (M + 1,)
        Increasing data parameters with ``u_bar[0] = u_0``, ``u_bar[-1] = u_m``.
    n_control : int
        n + 1, with p + 1 <= n + 1 <= M + 1.
    degree : int
        p.

    Returns
    -------
    ndarray, shape (n + p + 2,)
    """
    u_bar = np.asarray(u_bar, dtype=float)
    p = int(degree)
    n = int(n_control) - 1
    n_points = u_bar.size
    if not p + 1 <= n + 1 <= n_points:
        raise InputError(f"{n + 1} control points: need p + 1 = {p + 1} <= n + 1 <= M + 1 = {n_points} "
                         f"(number of data points)")
    j = np.arange(1, n - p + 1)
    d = n_points / (n - p + 1)  # Eq. 3.34
    i = np.floor(j * d).astype(int)  # Eq. 3.35
    alpha = j * d - i
    interior = (1.0 - alpha) * u_bar[i - 1] + alpha * u_bar[np.minimum(i, n_points - 1)]
    return np.concatenate([np.full(p + 1, u_bar[0]), interior, np.full(p + 1, u_bar[-1])])  # Eq. 3.33


# The data-driven start (the default; the 5 % rule above is the thesis'): one knot span per
# quarter turn of the path, placed where it turns, with a quarter of the knots spread by length.
TURN_PER_SPAN = 0.5 * np.pi
LENGTH_SHARE = 0.25
COARSE_POINTS = 256


def adaptive_knot_vector(u_bar: np.ndarray, q: np.ndarray, degree: int, tol: float, minimum: int) -> np.ndarray:
    """A clamped knot vector from the data's turning: few knots where the path is straight or
    gently curved, more where it turns (the tolerance loop inserts and removes from there).

    The turning is measured on ``COARSE_POINTS`` points of the path (equal chord-length steps),
    each turn less the angle noise of ``tol`` over a coarse chord, so that noisy dense data do
    not look curved. Every knot span holds a data parameter (Phi^T Phi of Eq. 3.46 stays
    regular without the jerk term); at least ``minimum`` control points.

    Parameters
    ----------
    u_bar : ndarray (N,)   chord-length parameters (Eq. 3.32).
    q : ndarray (N, d)     the points, mm.
    degree : int           p.
    tol : float            the position tolerance, mm (the noise floor of the turning).
    minimum : int          the fewest control points (end conditions and constraints).
    """
    u_bar = np.asarray(u_bar, dtype=float)
    p = int(degree)
    n = u_bar.size
    pick = np.unique(np.searchsorted(u_bar, np.linspace(u_bar[0], u_bar[-1], min(n, COARSE_POINTS))).clip(0, n - 1))
    g = q[pick]
    chords = np.diff(g, axis=0)
    length = np.linalg.norm(chords, axis=1)
    turn = np.zeros(pick.size)
    if pick.size >= 3:
        a, b = chords[:-1], chords[1:]
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(length[:-1] * length[1:], 1e-300)
        noise = 2.0 * tol / np.maximum(np.minimum(length[:-1], length[1:]), 1e-300)
        turn[1:-1] = np.maximum(np.arccos(np.clip(cos, -1.0, 1.0)) - noise, 0.0)
    total = float(turn.sum())
    spans = max(1, int(np.ceil(total / TURN_PER_SPAN)), minimum - p)
    share = np.cumsum(turn) / total if total > 0 else np.zeros(pick.size)
    F = (1.0 - LENGTH_SHARE) * share + LENGTH_SHARE * (u_bar[pick] - u_bar[0]) / (u_bar[-1] - u_bar[0])
    F = np.maximum.accumulate(F)
    targets = np.interp(np.arange(1, spans) / spans, F, u_bar[pick]) if spans > 1 else np.zeros(0)
    interior = every_span_holds_data(targets, u_bar)
    if interior.size + p + 1 < minimum:
        return averaged_knot_vector(u_bar, minimum, p)
    return np.concatenate([np.full(p + 1, u_bar[0]), interior, np.full(p + 1, u_bar[-1])])


def every_span_holds_data(targets: np.ndarray, u_bar: np.ndarray) -> np.ndarray:
    """Interior knots at the midpoints between the data parameters nearest ``targets``, dropping
    those that would leave a span without a data parameter inside it."""
    mids = 0.5 * (u_bar[:-1] + u_bar[1:])
    if not targets.size or mids.size < 2:
        return np.zeros(0)
    snapped = np.unique(mids[np.clip(np.searchsorted(mids, targets), 0, mids.size - 1)])
    inner = u_bar[1:-1]
    kept, last = [], u_bar[0]
    for t in snapped:
        if np.any((inner > last) & (inner < t)) and np.any((inner > t) & (inner < u_bar[-1])):
            kept.append(t)
            last = t
    return np.array(kept)
