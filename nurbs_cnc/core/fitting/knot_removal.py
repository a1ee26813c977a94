"""Which knots a converged fit can lose: the knot-removal error bound (Piegl & Tiller, Sec. 5.4).

The tolerance loop of Fig. 3.9 only inserts, so where one node would have done the loop may have
put two, and a fit started from too many control points keeps them. After convergence the loop
therefore tries to remove knots (:mod:`.tolerance_loop`), and this module says which are worth a
try: removing the simple interior knot u_r changes the curve by at most B_r, the distance between
the two solutions of the removal equations run from the left and from the right. A knot whose
bound fits in the slack its neighbourhood has left below the tolerance is a candidate; the refit
(the least squares does better than the bound) and the full check decide.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.geometry import NurbsCurve

__all__ = ["knot_density", "redistributed_knots", "removal_bounds"]


def _bounds(U: np.ndarray, P: np.ndarray, p: int, r: np.ndarray) -> np.ndarray:
    """B_r of removing each simple knot U[r] once (Piegl & Tiller A5.8 with t = 0, all r at once),
    from control points P (n + 1, d); shape (len(r),)."""
    u = U[r][:, None]
    first, last = r - p, r - 1
    width = p + 2                                   # temp[0] .. temp[last - first + 2]
    temp = np.zeros((r.size, width, P.shape[1]))
    temp[:, 0] = P[first - 1]
    temp[:, -1] = P[last + 1]
    i, j, ii, jj = first.copy(), last.copy(), 1, width - 2
    for _ in range(p // 2):                          # while j - i > 0: the same count for every r
        ai = (u[:, 0] - U[i]) / (U[i + p + 1] - U[i])
        aj = (u[:, 0] - U[j]) / (U[j + p + 1] - U[j])
        temp[:, ii] = (P[i] - (1.0 - ai)[:, None] * temp[:, ii - 1]) / ai[:, None]
        temp[:, jj] = (P[j] - aj[:, None] * temp[:, jj + 1]) / (1.0 - aj)[:, None]
        i, j, ii, jj = i + 1, j - 1, ii + 1, jj - 1
    if p % 2 == 0:                                   # j - i < 0: the two sweeps meet between points
        return np.linalg.norm(temp[:, ii - 1] - temp[:, jj + 1], axis=1)
    ai = ((u[:, 0] - U[i]) / (U[i + p + 1] - U[i]))[:, None]
    return np.linalg.norm(P[i] - (ai * temp[:, ii + 1] + (1.0 - ai) * temp[:, ii - 1]), axis=1)


def removal_bounds(curve: NurbsCurve) -> tuple[np.ndarray, np.ndarray]:
    """Interior simple knots (their values, (k,)) and the bound B_r of removing each, mm (k,).

    Knots of higher multiplicity are not offered (the fitter keeps interior knots simple).
    """
    U = curve.knots
    p = curve.degree
    r = np.arange(p + 1, U.size - p - 1)
    simple = (U[r] != U[r - 1]) & (U[r] != U[r + 1])
    r = r[simple]
    if not r.size:
        return np.zeros(0), np.zeros(0)
    return U[r].astype(float), _bounds(U, curve.control_points, p, r)


def knot_density(curves, tolerances) -> tuple[np.ndarray, np.ndarray]:
    """Where a spline of this degree needs its knots (de Boor's NEWNOT), from a converged fit.

    The error of a degree-p spline on a span of length h is ~ h^(p+1) |f^(p+1)| / (p+1)!, so the
    spans for an error e everywhere are ~ (e / |f^(p+1)|)^(1/(p+1)) long: knots equidistribute
    the density (|f^(p+1)| / e)^(1/(p+1)). |f^(p+1)| is estimated from the jumps of the (piecewise
    constant) p-th derivative of the fit at its breakpoints, over half the neighbouring spans.

    Parameters
    ----------
    curves : sequence of NurbsCurve on one knot vector (the tool tip and the tool-axis spline).
    tolerances : the error each may make, mm (tol_position, H tol_orientation).

    Returns
    -------
    breaks (l + 1,) and the cumulative density G (l + 1,) at them, G[0] = 0 (piecewise linear).
    """
    first = curves[0]
    p = first.degree
    breaks = np.unique(first.knots)
    density = np.zeros(breaks.size - 1)
    middle = 0.5 * (breaks[:-1] + breaks[1:])
    for curve, tol in zip(curves, tolerances):
        D = curve(middle, p)                                        # f^(p) per span, (l, d)
        if breaks.size > 2:
            jump = np.linalg.norm(np.diff(D, axis=0), axis=1) / (0.5 * (breaks[2:] - breaks[:-2]))
            at_span = 0.5 * (np.concatenate(([jump[0]], jump)) + np.concatenate((jump, [jump[-1]])))
        else:
            at_span = np.zeros(1)
        density = np.maximum(density, (at_span / tol) ** (1.0 / (p + 1)))
    # A floor keeps straight stretches from losing every knot at once (the fit still has to follow
    # them between the points).
    density = np.maximum(density, 1e-2 * float(density.max(initial=0.0)) + 1e-300)
    G = np.concatenate(([0.0], np.cumsum(density * np.diff(breaks))))
    return breaks, G


def redistributed_knots(breaks: np.ndarray, G: np.ndarray, n_control: int, degree: int) -> np.ndarray:
    """Interior knots (n_control - degree - 1,) that cut G into equal parts."""
    spans = n_control - degree
    if spans <= 1:
        return np.zeros(0)
    return np.interp(np.arange(1, spans) / spans * G[-1], G, breaks)
