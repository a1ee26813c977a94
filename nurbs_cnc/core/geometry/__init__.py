"""Geometry core: NURBS curves, basis design matrices, knot/node insertion, arc length, point
projection and the double-spline toolpath (thesis Sec. 3.2, 3.3, 3.4.1, 3.5)."""
from __future__ import annotations

from nurbs_cnc.core.geometry.basis import (
    basis_integral,
    derivative_operator,
    design_matrix,
    distinct_knots,
    gram_matrix,
    validate_knots,
)
from nurbs_cnc.core.geometry.nurbs import NurbsCurve

__all__ = [
    "NurbsCurve",
    "basis_integral",
    "derivative_operator",
    "design_matrix",
    "distinct_knots",
    "gram_matrix",
    "validate_knots",
]
