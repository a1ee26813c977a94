"""End conditions of the fit: C^2 start (thesis Eq. 3.20-3.22), fixed end point, C^2 seam.

Default (real use): only the end points are fixed, and a closed path's seam is made C^r by
equality constraints between the two ends, C^(k)(u_0) = C^(k)(u_m) for k = 1..r (rows of L P = 0
in Eq. 3.44), so no estimated derivative can pull the fit off the data. The thesis' conditions
below stay available (``start_continuity`` 1 or 2).

The thesis fixes the first three control points from the start point and the first and second
derivatives there, and the last control point at the end point (Sec. 3.4, 3.4.4). With unit
weights Eq. 3.20-3.21 read

    P_1 = P_0 + (u_{p+1} - u_1) / p * C'(u_0)                                     (Eq. 3.20)
    P_2 = P_1 + (u_{p+2} - u_2) [(u_{p+1} - u_2) / (p (p - 1)) C''(u_0)
                                 + (P_1 - P_0) / (u_{p+1} - u_1)]                 (Eq. 3.21)

(Eq. 3.21 expanded; the A^(2) of Eq. 3.22 is C'' when all weights are 1). A closed path gets the
mirror image at its end, so the seam is C^2 in u (and hence geometrically): the end is the start
of the reversed curve, whose knots are ``u_0 + u_m - U[::-1]`` and whose first derivative changes
sign.

The derivatives come from the data by local polynomial fits in the chord parameter (Erkorkmaz's
cubic derivative estimation, Sec. 3.4): a least-squares cubic through the first points, or, at the
seam of a closed path, through the points on both sides of it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import scipy.sparse as sp

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry import design_matrix

__all__ = ["EndConditions", "estimate_end_derivatives", "start_control_points", "end_control_points"]


def _polynomial_derivatives(t: np.ndarray, q: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares polynomial through (t, q) and its value, 1st and 2nd derivative at t = 0.

    Returns (3, d). ``t`` is rescaled internally for conditioning.
    """
    scale = np.max(np.abs(t))
    V = np.vander(t / scale, degree + 1, increasing=True)
    coef, *_ = np.linalg.lstsq(V, q, rcond=None)
    return np.stack([coef[0], coef[1] / scale, 2.0 * coef[2] / scale**2])


def estimate_end_derivatives(u_bar: np.ndarray, q: np.ndarray, *, closed: bool = False, window: int = 7,
                             degree: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """C'(u_0) and C''(u_0) of the data, each shape (d,), in mm per unit u (per unit u^2).

    Open path: a least-squares polynomial of ``degree`` through the first ``window`` points in
    ``u_bar``. Closed path (``q[0] == q[-1]``): through ``window`` points centred on the seam, the
    points before it shifted by the domain length, so the estimate is a central one.
    """
    u_bar = np.asarray(u_bar, dtype=float)
    q = np.asarray(q, dtype=float)
    n_points = u_bar.size
    if closed:
        half = max(window // 2, (degree + 2) // 2)
        half = min(half, (n_points - 2) // 2)
        period = u_bar[-1] - u_bar[0]
        before = np.arange(n_points - 1 - half, n_points - 1)  # q[-1] repeats q[0]
        after = np.arange(0, half + 1)
        t = np.concatenate([u_bar[before] - period, u_bar[after]]) - u_bar[0]
        values = np.vstack([q[before], q[after]])
    else:
        count = min(max(window, degree + 1), n_points)
        t = u_bar[:count] - u_bar[0]
        values = q[:count]
    deg = min(degree, t.size - 1)
    D = _polynomial_derivatives(t, values, deg)
    d2 = D[2] if deg >= 2 else np.zeros(q.shape[1])
    return D[1], d2


def start_control_points(knots: np.ndarray, degree: int, q0, d1, d2, order: int = 2) -> np.ndarray:
    """P_0 .. P_order matching C, C', C'' at u_0 (Eq. 3.20-3.21, unit weights), shape (order + 1, d)."""
    U = np.asarray(knots, dtype=float)
    p = int(degree)
    P = [np.asarray(q0, dtype=float)]
    if order >= 1:
        h1 = U[p + 1] - U[1]
        P.append(P[0] + h1 / p * np.asarray(d1, dtype=float))  # Eq. 3.20
    if order >= 2:
        h2 = U[p + 2] - U[2]
        P.append(P[1] + h2 * ((U[p + 1] - U[2]) / (p * (p - 1)) * np.asarray(d2, dtype=float)
                              + (P[1] - P[0]) / h1))  # Eq. 3.21
    return np.array(P)


def end_control_points(knots: np.ndarray, degree: int, qM, d1, d2, order: int = 2) -> np.ndarray:
    """P_{n-order} .. P_n matching C, C', C'' at u_m, shape (order + 1, d) (mirror of Eq. 3.20-3.21)."""
    U = np.asarray(knots, dtype=float)
    reflected = U[0] + U[-1] - U[::-1]
    return start_control_points(reflected, degree, qM, -np.asarray(d1, dtype=float), d2, order)[::-1]


@dataclass(frozen=True)
class EndConditions:
    """Which control points the data fix, and to what (Sec. 3.4, Eq. 3.40-3.41).

    Attributes
    ----------
    start : ndarray, shape (3, d)
        C(u_0), C'(u_0), C''(u_0) (mm, mm/u, mm/u^2).
    end : ndarray, shape (3, d)
        C(u_m) and, for a closed path, the seam derivatives (equal to the start ones).
    start_order : int
        Continuity fixed at the start: 0 (point), 1 (tangent), 2 (curvature; the thesis).
    end_order : int
        ``start_order`` for a closed path; for an open one 0 (fixed end point) or higher (the end's
        derivatives too, estimated from the last points as the start's are).
    periodic : int
        A closed path's seam continuity imposed by equality of the derivatives 1..periodic at both
        ends (no estimate; with start_order = end_order = 0).
    """

    start: np.ndarray
    end: np.ndarray
    start_order: int = 2
    end_order: int = 0
    periodic: int = 0

    @classmethod
    def from_data(cls, u_bar, q, *, closed: bool, order: int = 2, window: int = 7,
                  end_order: int = 0, periodic: int = 0) -> "EndConditions":
        """``end_order`` applies to an open path (a closed one takes ``order`` at its seam, or, with
        order 0, ``periodic`` equality constraints)."""
        q = np.asarray(q, dtype=float)
        if closed and order == 0 and periodic:
            zero = np.zeros((2, q.shape[1]))
            return cls(start=np.vstack([q[:1], zero]), end=np.vstack([q[-1:], zero]), start_order=0, end_order=0,
                       periodic=int(periodic))
        d1, d2 = estimate_end_derivatives(u_bar, q, closed=closed, window=window)
        start = np.stack([q[0], d1, d2])
        if closed:
            return cls(start=start, end=np.stack([q[-1], d1, d2]), start_order=int(order), end_order=int(order))
        if end_order:
            # The start's estimate run backwards: in u_m - u the reversed data's slope is -C'(u_m).
            u_bar = np.asarray(u_bar, dtype=float)
            e1, e2 = estimate_end_derivatives(u_bar[-1] - u_bar[::-1], q[::-1], window=window)
            end = np.stack([q[-1], -e1, e2])
        else:
            end = np.stack([q[-1], np.zeros_like(d1), np.zeros_like(d2)])
        return cls(start=start, end=end, start_order=int(order), end_order=int(end_order))

    @property
    def n_fixed(self) -> int:
        """Number of control points the conditions fix."""
        return self.start_order + 1 + self.end_order + 1

    def fixed_control_points(self, knots: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
        """Indices (k,) and values (k, d) of the fixed control points for this knot vector."""
        U = np.asarray(knots, dtype=float)
        p = int(degree)
        n_control = U.size - p - 1
        if n_control < self.n_fixed:
            raise InputError(f"{n_control} control points cannot hold the {self.n_fixed} fixed by the end conditions")
        if self.start_order > p:
            raise InputError(f"a degree-{p} curve cannot take C^{self.start_order} end conditions")
        head = start_control_points(U, p, *self.start, order=self.start_order)
        tail = end_control_points(U, p, *self.end, order=self.end_order)
        index = np.concatenate([np.arange(self.start_order + 1),
                                np.arange(n_control - self.end_order - 1, n_control)])
        return index, np.vstack([head, tail])

    def equality_rows(self, knots: np.ndarray, degree: int, d: int) -> tuple[sp.csr_array, np.ndarray]:
        """L (r, d (n + 1)) and xi (r,) of the periodic seam: C^(k)(u_0) - C^(k)(u_m) = 0, k = 1..periodic."""
        U = np.asarray(knots, dtype=float)
        n_cols = (U.size - degree - 1) * d
        if not self.periodic:
            return sp.csr_array((0, n_cols)), np.zeros(0)
        eye = sp.identity(d, format="csr")
        rows = [sp.kron(design_matrix(U, degree, [U[0]], nu=k) - design_matrix(U, degree, [U[-1]], nu=k), eye)
                for k in range(1, self.periodic + 1)]
        return sp.csr_array(sp.vstack(rows, format="csr")), np.zeros(d * self.periodic)
