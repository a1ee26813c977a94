"""Geometry core: NURBS curves, basis design matrices, knot/node insertion, arc length, point
projection and the double-spline toolpath (thesis Sec. 3.2, 3.3, 3.4.1, 3.5).

Pure numpy/scipy. Parameters ``u`` are dimensionless, lengths mm.
"""
from __future__ import annotations

from nurbs_cnc.core.geometry.arclength import (
    ArcLengthTable,
    QuadratureResult,
    adaptive_simpson38,
    arc_length,
    parametric_speed,
)
from nurbs_cnc.core.geometry.arclength_inverse import arc_length_inverse
from nurbs_cnc.core.geometry.basis import (
    basis_integral,
    check_parameters,
    derivative_operator,
    design_matrix,
    distinct_knots,
    gram_matrix,
    validate_knots,
)
from nurbs_cnc.core.geometry.double_spline import DoubleSpline
from nurbs_cnc.core.geometry.knots import insert_knot, insert_knot_arrays, insert_node, node_insertion_knot
from nurbs_cnc.core.geometry.nurbs import NurbsCurve
from nurbs_cnc.core.geometry.projection import ProjectionResult, project_points

__all__ = [
    "ArcLengthTable",
    "DoubleSpline",
    "NurbsCurve",
    "ProjectionResult",
    "QuadratureResult",
    "adaptive_simpson38",
    "arc_length",
    "arc_length_inverse",
    "basis_integral",
    "check_parameters",
    "derivative_operator",
    "design_matrix",
    "distinct_knots",
    "gram_matrix",
    "insert_knot",
    "insert_knot_arrays",
    "insert_node",
    "node_insertion_knot",
    "parametric_speed",
    "project_points",
    "validate_knots",
]
