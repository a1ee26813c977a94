"""The cubic NURBS curve with extreme knot conditions of Sec. 3.5 (Fig. 3.25, Table 3.1).

Eight interior knots packed into [0.40001, 0.40008] confine the middle "fan" to a 7e-5 wide
parameter range; quadrature that ignores the knot spans misses it at loose tolerances.
"""
from __future__ import annotations

NAME = "extreme_knot"
DESCRIPTION = "Cubic NURBS with 8 interior knots in [0.40001, 0.40008] (Fig. 3.25, Table 3.1); 2-D, 247.1732 mm"

DEGREE = 3
CONTROL_POINTS = [[0, 0], [10, 0], [20, 0], [50, 0], [0, 10], [0, 30], [20, 50], [40, 50],
                  [50, 0], [50, 30], [50, 40], [50, 50]]
WEIGHTS = [1, 1, 1, 5, 1, 1, 1, 1, 5, 1, 1, 1]
KNOTS = [0, 0, 0, 0, 0.40001, 0.40002, 0.40003, 0.40004, 0.40005, 0.40006, 0.40007, 0.40008, 1, 1, 1, 1]
# The thesis' "true length" tolerance (Sec. 3.5).
ARC_LENGTH_EPS = 1e-8


def curve():
    from nurbs_cnc.core.geometry import NurbsCurve

    return NurbsCurve(CONTROL_POINTS, KNOTS, DEGREE, WEIGHTS)


def build():
    from nurbs_cnc.core.geometry import DoubleSpline, arc_length
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    c = curve()
    return ToolpathDocument.from_spline(
        DoubleSpline(c),
        source={"id": NAME, "reference": "Siu 2011, Sec. 3.5, Fig. 3.25"},
        arc_length=arc_length(c, ARC_LENGTH_EPS),
    )
