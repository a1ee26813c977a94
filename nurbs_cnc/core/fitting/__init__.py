"""Toolpath fitting: the double-spline global approximation of thesis Ch. 3 (Sec. 3.3-3.4).

``fit_toolpath(cl, options) -> FitResult`` is the entry; the modules hold one step each:
parameters (Eq. 3.31-3.32), knot_vector (Eq. 3.33-3.35), start_constraints (Eq. 3.20-3.22),
constraints (Eq. 3.42-3.43), objectives (Eq. 3.38, 3.61, 3.65), kkt (Eq. 3.44-3.46),
lower_spline / upper_spline (Eq. 3.47, 3.54), parameter_correction (Eq. 3.48-3.53), chord_error
(Eq. 3.55-3.59), tolerance_loop (Fig. 3.9), result, fit. The toolpath document of a result is
io's business (:func:`nurbs_cnc.io.toolpath_document.from_fit`).
"""
from __future__ import annotations

from nurbs_cnc.core.fitting.constraints import DerivativeConstraint, PositionConstraint, TangentConstraint
from nurbs_cnc.core.fitting.fit import FitOptions, fit_toolpath, prepare_problem
from nurbs_cnc.core.fitting.lower_spline import ObjectiveWeights
from nurbs_cnc.core.fitting.result import FitReport, FitResult, FitStatus, IterationRecord, SeamReport

__all__ = [
    "DerivativeConstraint", "FitOptions", "FitReport", "FitResult", "FitStatus", "IterationRecord",
    "ObjectiveWeights", "PositionConstraint", "SeamReport", "TangentConstraint", "fit_toolpath", "prepare_problem",
]
