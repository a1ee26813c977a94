"""The initial knot vector of the global approximation (thesis Eq. 3.33-3.35, after Piegl & Tiller).

Interior knots are averages of the data parameters chosen so that every knot span holds data
(``d = (M + 1) / (n - p + 1) >= 1`` points per span), which keeps ``Phi^T Phi`` of Eq. 3.46
non-singular.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["initial_control_point_count", "averaged_knot_vector"]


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
