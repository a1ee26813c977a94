"""One constrained least-squares spline fit at fixed parameters (thesis Eq. 3.40-3.46, 3.64-3.66).

The lower (tool-tip) spline C(u) is fitted to the CC points q^t; the upper spline reuses the same
routine on the updated data of Eq. 3.47 (:mod:`.upper_spline`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.fitting.constraints import constraint_rows
from nurbs_cnc.core.fitting.kkt import solve_kkt
from nurbs_cnc.core.fitting.objectives import chord_objective, jerk_objective, point_objective
from nurbs_cnc.core.fitting.start_constraints import EndConditions

__all__ = ["ObjectiveWeights", "fit_spline", "fit_lower_spline"]


@dataclass(frozen=True)
class ObjectiveWeights:
    """gamma (point error), beta (chord error) and alpha (jerk) of Eq. 3.66 (dimensionless)."""

    gamma: float = 1.0
    beta: float = 1.0e3
    alpha: float = 1.0e-8


def fit_spline(q: np.ndarray, u_bar: np.ndarray, knots: np.ndarray, degree: int, weights: ObjectiveWeights,
               ends: EndConditions, constraints=()) -> np.ndarray:
    """Control points (n + 1, d) minimizing gamma J_L + beta J_Q + alpha J_K (Eq. 3.66).

    Parameters
    ----------
    q : ndarray (M + 1, d)
        Data points, mm.
    u_bar : ndarray (M + 1,)
        Their parameters, increasing, on the knots' domain.
    knots, degree : the clamped knot vector U and p.
    ends : EndConditions
        Fixes the first ``start_order + 1`` and last ``end_order + 1`` control points (Eq. 3.20-3.21).
    constraints : sequence of PositionConstraint / DerivativeConstraint / TangentConstraint
        Extra equality constraints (Eq. 3.42-3.44), through Lagrange multipliers (Eq. 3.45-3.46).
    """
    q = np.asarray(q, dtype=float)
    d = q.shape[1]
    form = point_objective(knots, degree, u_bar, q).scaled(weights.gamma)
    if weights.beta:
        form = form + chord_objective(knots, degree, u_bar, q).scaled(weights.beta)
    if weights.alpha:
        form = form + jerk_objective(knots, degree, d).scaled(weights.alpha)
    index, values = ends.fixed_control_points(knots, degree)
    fixed = (d * index[:, None] + np.arange(d)).reshape(-1)
    L, xi = constraint_rows(constraints, knots, degree, u_bar, q)
    x, _ = solve_kkt(form.hessian, form.linear, fixed, values.reshape(-1), L, xi)
    return x.reshape(-1, d)


def fit_lower_spline(q, u_bar, knots, degree, weights, ends, constraints=()) -> np.ndarray:
    """The tool-tip spline C(u) (Sec. 3.4): :func:`fit_spline` on the CC points."""
    return fit_spline(q, u_bar, knots, degree, weights, ends, constraints)
