"""The upper (tool-axis) spline and the orientation error (thesis Eq. 3.47, 3.54, Sec. 3.4.1).

The upper spline shares the knots and parameters of the lower one. Its data are offsets of the
*fitted* lower spline along the reference orientation (Eq. 3.47), so the lower spline's fitting
error does not enter the orientation a second time:

    q^o_k = C(u_bar_k) + H O^ref_k

with H the tool-axis length (mm).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.fitting.lower_spline import ObjectiveScale, ObjectiveWeights, fit_spline
from nurbs_cnc.core.fitting.start_constraints import EndConditions
from nurbs_cnc.core.geometry import NurbsCurve

__all__ = ["upper_data", "fit_upper_spline", "orientation_errors"]


def upper_data(lower: NurbsCurve, u_bar: np.ndarray, orientation: np.ndarray, tool_axis_length: float) -> np.ndarray:
    """q^o = C(u_bar) + H O^ref (Eq. 3.47), shape (M + 1, 3); ``orientation`` unit vectors (M + 1, 3)."""
    return lower(u_bar) + tool_axis_length * orientation


def fit_upper_spline(lower: NurbsCurve, u_bar: np.ndarray, orientation: np.ndarray, tool_axis_length: float,
                     weights: ObjectiveWeights, *, closed: bool, start_order: int = 2,
                     window: int = 7, periodic: int = 0, scale: ObjectiveScale | None = None) -> NurbsCurve:
    """C^up(u) on the lower spline's knots, fitted to Eq. 3.47's data at the lower parameters."""
    q_up = upper_data(lower, u_bar, orientation, tool_axis_length)
    ends = EndConditions.from_data(u_bar, q_up, closed=closed, order=start_order, window=window, periodic=periodic)
    P = fit_spline(q_up, u_bar, lower.knots, lower.degree, weights, ends, scale=scale)
    return NurbsCurve(P, lower.knots, lower.degree)


def orientation_errors(lower: NurbsCurve, upper: NurbsCurve, u_bar: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """e_theta_k = atan2(|O^r x O|, O^r . O) (Eq. 3.54) at the data parameters, rad, shape (M + 1,)."""
    TA = upper(u_bar) - lower(u_bar)  # Eq. 3.30
    cross = np.linalg.norm(np.cross(reference, TA), axis=1)
    dot = np.sum(reference * TA, axis=1)
    # atan2 of the unnormalized pair is the angle itself: the norms cancel.
    return np.arctan2(cross, dot)
