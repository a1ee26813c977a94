"""Knot insertion (Eq. 3.26-3.28) and node insertion (Eq. 3.23-3.25).

Both leave the curve unchanged and add one control point. The array variants work on the
homogeneous control points ``P^w = [w P, w]`` (Eq. 3.27), so the fitter can use them on raw
(knots, control points) data; the NurbsCurve variants wrap them.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry.nurbs import NurbsCurve

__all__ = ["insert_knot", "insert_knot_arrays", "insert_node", "node_insertion_knot"]


def insert_knot_arrays(knots, degree: int, homogeneous_points, u_hat: float):
    """Boehm's knot insertion on arrays (Eq. 3.26-3.28).

    Parameters
    ----------
    knots : ndarray, shape (m + 1,)
        Clamped knot vector (not re-validated here: pass a valid one).
    degree : int
        p.
    homogeneous_points : ndarray, shape (n + 1, c)
        P^w (or plain control points of a B-spline: the rule is linear in the points).
    u_hat : float
        Knot to insert, strictly inside (u_0, u_m).

    Returns
    -------
    (knots, points) : ndarrays of shapes (m + 2,) and (n + 2, c).

    Raises
    ------
    DomainError if ``u_hat`` is not strictly inside the domain; InputError if the knot already has
    multiplicity p (one more would make the curve discontinuous).
    """
    U = np.asarray(knots, dtype=float)
    Pw = np.asarray(homogeneous_points, dtype=float)
    p = int(degree)
    u_hat = float(u_hat)
    if not np.isfinite(u_hat) or not U[0] < u_hat < U[-1]:
        raise DomainError(
            f"knot to insert u = {u_hat!r} must lie strictly inside the domain ({float(U[0])!r}, {float(U[-1])!r})")
    mult = int(np.count_nonzero(U == u_hat))
    if mult >= p:
        raise InputError(f"knot u = {u_hat!r} already has multiplicity {mult} = p; cannot insert it again")
    k = int(np.searchsorted(U, u_hat, side="right")) - 1  # u_hat in [u_k, u_{k+1})
    i = np.arange(Pw.shape[0] + 1)
    # Eq. 3.28: alpha_i = 1 for i <= k - p, (u_hat - u_i)/(u_{i+p} - u_i) for k-p+1 <= i <= k,
    # 0 for i >= k + 1. In the middle range u_{i+p} >= u_{k+1} > u_hat >= u_k >= u_i, so the
    # denominator is positive.
    mid = (i >= k - p + 1) & (i <= k)
    alpha = (i <= k - p).astype(float)
    im = i[mid]
    alpha[mid] = (u_hat - U[im]) / (U[im + p] - U[im])
    padded = np.vstack([Pw[:1], Pw, Pw[-1:]])  # P_{-1} and P_{n+1} are multiplied by zero
    R = alpha[:, None] * padded[1:] + (1.0 - alpha[:, None]) * padded[:-1]
    return np.insert(U, k + 1, u_hat), R


def insert_knot(curve: NurbsCurve, u_hat: float, times: int = 1) -> NurbsCurve:
    """The same curve with knot ``u_hat`` inserted ``times`` times (Eq. 3.26-3.28)."""
    U = curve.knots
    Pw = curve.homogeneous_control_points if curve.is_rational else curve.control_points
    for _ in range(int(times)):
        U, Pw = insert_knot_arrays(U, curve.degree, Pw, u_hat)
    if curve.is_rational:
        w = Pw[:, -1]
        return NurbsCurve(Pw[:, :-1] / w[:, None], U, curve.degree, w)
    return NurbsCurve(Pw, U, curve.degree)


def node_insertion_knot(knots, degree: int, u_star: float) -> float:
    """The knot u_hat whose insertion places a node exactly at ``u_star`` (Eq. 3.23-3.25).

    With nodes t_k <= u* <= t_{k+1} bracketing u*, inserting u_hat in [u_{k+1}, u_{k+p+1}] makes the
    new node t_{k+1} = (u_hat + sum_{j=2..p} u_{k+j}) / p whatever the insertion position, so
    Eq. 3.25 gives u_hat = p u* - sum_{j=2..p} u_{k+j}, always inside that range.

    Eq. 3.24 picks k as the node *nearest* to u*; that only works when the nearest node lies below
    u*. Here k is the bracketing node below u* (the same k in that case).
    """
    U = np.asarray(knots, dtype=float)
    p = int(degree)
    u_star = float(u_star)
    if not np.isfinite(u_star) or not U[0] < u_star < U[-1]:
        raise DomainError(
            f"node position u* = {u_star!r} must lie strictly inside the domain ({float(U[0])!r}, {float(U[-1])!r})")
    c = np.concatenate(([0.0], np.cumsum(U)))
    n1 = U.size - p - 1
    t = (c[np.arange(n1) + p + 1] - c[np.arange(n1) + 1]) / p  # Eq. 3.23
    k = int(np.clip(np.searchsorted(t, u_star, side="right") - 1, 0, n1 - 2))
    u_hat = p * u_star - float(np.sum(U[k + 2: k + p + 1]))  # Eq. 3.25
    # Rounding can push u_hat a hair outside [u_{k+1}, u_{k+p+1}]; the node formula holds on the
    # closed range, so clip.
    return float(np.clip(u_hat, U[k + 1], U[k + p + 1]))


def insert_node(curve: NurbsCurve, u_star: float) -> NurbsCurve:
    """The same curve with one more control point whose node t_{k+1} is ``u_star`` (Eq. 3.25).

    The new control point has its largest influence at u*, which is what the fitter wants where
    the point error is largest (Sec. 3.4.1).
    """
    return insert_knot(curve, node_insertion_knot(curve.knots, curve.degree, u_star))
