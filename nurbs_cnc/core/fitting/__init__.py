"""Toolpath fitting: the double-spline global approximation of thesis Ch. 3 (Sec. 3.3-3.4).

``fit_toolpath(cl, options) -> FitResult`` is the entry; the modules hold one step each:
parameters (Eq. 3.31-3.32), knot_vector (Eq. 3.33-3.35), start_constraints (Eq. 3.20-3.22),
constraints (Eq. 3.42-3.43), objectives (Eq. 3.38, 3.61, 3.65), kkt (Eq. 3.44-3.46),
lower_spline / upper_spline (Eq. 3.47, 3.54), parameter_correction (Eq. 3.48-3.53), chord_error
(Eq. 3.55-3.59), tolerance_loop (Fig. 3.9), result, fit. The toolpath document of a result is
io's business (:func:`nurbs_cnc.io.toolpath_document.from_fit`).

Names are exported lazily (nurbs_cnc.core._lazy), for start-up time: a node declares its
parameters from the light modules here (the settings) and imports scipy at its first request.
"""
from __future__ import annotations

from nurbs_cnc.core._lazy import lazy_exports

__all__ = lazy_exports(globals(), {
    "constraints": ("DerivativeConstraint", "PositionConstraint", "TangentConstraint"),
    "options": ("FitOptions",),
    "fit": ("fit_toolpath", "prepare_problem"),
    "lower_spline": ("ObjectiveWeights",),
    "result": ("FitReport", "FitResult", "FitStatus", "IterationRecord", "SeamReport"),
})
