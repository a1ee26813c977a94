"""Quadrature chord error (thesis Eq. 3.55-3.59): the measure behind the chord tolerance.

    Q_e = sum_k int_{u_bar_k}^{u_bar_k+1} |(I - D_k)(C(u) - q_k)| du

integrated per chord by the adaptive Simpson 3/8 rule of the geometry core (one top-level
interval per chord, so the integrand switches chords exactly at the data parameters).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.fitting.objectives import chord_directions
from nurbs_cnc.core.geometry import NurbsCurve
from nurbs_cnc.core.geometry.arclength import adaptive_simpson38

__all__ = ["chord_errors"]


def chord_errors(curve: NurbsCurve, q: np.ndarray, u_bar: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Q_ek for every chord k = 0..M-1 (Eq. 3.56), shape (M,), mm times parameter units.

    ``eps`` is the tolerance of Eq. 3.59 per chord. A chord whose two parameters coincide
    contributes 0.
    """
    q = np.asarray(q, dtype=float)
    u_bar = np.asarray(u_bar, dtype=float)
    t = chord_directions(q)
    u0, um = float(u_bar[0]), float(u_bar[-1])
    edges = np.unique(u_bar)
    # The chord each top-level interval [edges_j, edges_j+1] belongs to: the last k with u_bar_k = edges_j.
    chord_of = np.searchsorted(u_bar, edges[:-1], side="right") - 1

    def integrand(u, span):
        k = chord_of[span]
        a = curve(u) - q[k]
        e = a - np.sum(a * t[k], axis=1, keepdims=True) * t[k]  # (C - q_k)(I - D_k), Eq. 3.56
        return np.linalg.norm(e, axis=1)

    result = adaptive_simpson38(integrand, u0, um, eps, breakpoints=edges, pass_span=True)
    out = np.zeros(u_bar.size - 1)
    out[chord_of] = result.piece_values
    return out
