"""One constrained least-squares spline fit at fixed parameters (thesis Eq. 3.40-3.46, 3.64-3.66).

The lower (tool-tip) spline C(u) is fitted to the CC points q^t; the upper spline reuses the same
routine on the updated data of Eq. 3.47 (:mod:`.upper_spline`).

Eq. 3.66 as printed sums over the points and integrates over u in [0, 1], so its terms grow with
the number of points and (the jerk, as L^5) with the path's length, and one set of weights cannot
serve a 10 mm path of 50 points and a 2 m path of 50 000. The scale-free form (the default,
:class:`ObjectiveScale`) divides each term by what it grows with::

    J = gamma / N sum_k |e_k|^2                      point error, a mean over the points
      + beta / N_c sum_k |e_Q,k|^2                  e_Q,k = J_Q's chord integral / du_k: the mean
                                                     normal offset from chord k (Eq. 3.60)
      + alpha / N int Delta(u)^5 |C_uuu|^2 du        Delta(u): the data spacing there, in u

so that gamma, beta and alpha are dimensionless and the jerk term smooths over about alpha^(1/6)
data spacings wherever the data are (it regularizes below the data's resolution and leaves what
they resolve: a 3 mm turn sampled at 1.2 mm as well as a 2 m sweep sampled at 5 mm).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from nurbs_cnc.core.fitting.constraints import constraint_rows
from nurbs_cnc.core.fitting.kkt import solve_kkt
from nurbs_cnc.core.fitting.objectives import chord_objective, jerk_objective, point_objective
from nurbs_cnc.core.fitting.start_constraints import EndConditions

__all__ = ["ObjectiveScale", "ObjectiveWeights", "fit_spline", "fit_lower_spline"]


@dataclass(frozen=True)
class ObjectiveWeights:
    """gamma (point error), beta (chord error) and alpha (jerk) of Eq. 3.66 (dimensionless)."""

    gamma: float = 1.0
    beta: float = 1.0e3
    alpha: float = 1.0e-8


@dataclass(frozen=True, eq=False)
class ObjectiveScale:
    """The factors that make Eq. 3.66 scale-free (module doc), from the data's chord-length
    parameters u0 (N,) (Eq. 3.31-3.32), which fix the data spacing once.

    Attributes
    ----------
    point : ndarray (N,)
        1 / N per point.
    chord : ndarray (N - 1,)
        1 / (N_c du0_k^2) per chord: J_Q's chord integral becomes the mean offset over the chord.
    spacing : ndarray (N - 1,)
        du0_k, the data spacing per chord (in u).
    smoothing : ndarray (N - 1,) or None
        Extra factor of the jerk term per chord (the loop raises it where the curve leaves the
        polyline between two points that hold no knot's worth of data); None: 1.
    """

    point: np.ndarray
    chord: np.ndarray
    spacing: np.ndarray
    smoothing: np.ndarray | None = None

    @classmethod
    def from_parameters(cls, u0: np.ndarray) -> "ObjectiveScale":
        u0 = np.asarray(u0, dtype=float)
        du = np.diff(u0)
        du = np.maximum(du, 1e-6 * float(np.median(du)))
        return cls(point=np.full(u0.size, 1.0 / u0.size), chord=1.0 / (du.size * du * du), spacing=du)

    def span_weights(self, knots: np.ndarray, u_bar: np.ndarray) -> np.ndarray:
        """Delta^5 / N for every non-empty knot span: the data spacing of the chord at its middle."""
        breaks = np.unique(knots)
        middle = 0.5 * (breaks[:-1] + breaks[1:])
        k = np.clip(np.searchsorted(u_bar, middle, side="right") - 1, 0, self.spacing.size - 1)
        weights = self.spacing[k] ** 5 / self.point.size
        return weights if self.smoothing is None else weights * self.smoothing[k]


def fit_spline(q: np.ndarray, u_bar: np.ndarray, knots: np.ndarray, degree: int, weights: ObjectiveWeights,
               ends: EndConditions, constraints=(), scale: ObjectiveScale | None = None) -> np.ndarray:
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
    scale : ObjectiveScale or None
        The scale-free factors; None: Eq. 3.66 as printed.
    """
    q = np.asarray(q, dtype=float)
    d = q.shape[1]
    form = point_objective(knots, degree, u_bar, q, None if scale is None else scale.point).scaled(weights.gamma)
    if weights.beta:
        chord = chord_objective(knots, degree, u_bar, q, None if scale is None else scale.chord)
        form = form + chord.scaled(weights.beta)
    if weights.alpha:
        spans = None if scale is None else scale.span_weights(knots, u_bar)
        form = form + jerk_objective(knots, degree, d, spans).scaled(weights.alpha)
    index, values = ends.fixed_control_points(knots, degree)
    fixed = (d * index[:, None] + np.arange(d)).reshape(-1)
    L, xi = constraint_rows(constraints, knots, degree, u_bar, q)
    seam, zero = ends.equality_rows(knots, degree, d)
    if seam.shape[0]:
        L, xi = sp.csr_array(sp.vstack([L, seam], format="csr")), np.concatenate([xi, zero])
    x, _ = solve_kkt(form.hessian, form.linear, fixed, values.reshape(-1), L, xi)
    return x.reshape(-1, d)


def fit_lower_spline(q, u_bar, knots, degree, weights, ends, constraints=(), scale=None) -> np.ndarray:
    """The tool-tip spline C(u) (Sec. 3.4): :func:`fit_spline` on the CC points."""
    return fit_spline(q, u_bar, knots, degree, weights, ends, constraints, scale)
