"""geomdl's evaluation of a NurbsCurve: the reference the program tests check our curves against
(independent of our evaluator)."""
from __future__ import annotations

import numpy as np
from geomdl import NURBS


def geomdl_points(curve, n: int = 400) -> np.ndarray:
    """(n, dim) points of ``curve`` evaluated by geomdl (rational, weights applied by geomdl) at n
    parameters evenly spaced over its domain."""
    g = NURBS.Curve()
    g.degree = curve.degree
    g.ctrlpts = curve.control_points.tolist()
    g.weights = curve.weights.tolist()
    g.knotvector = curve.knots.tolist()
    return np.array(g.evaluate_list(np.linspace(*curve.domain, n).tolist()))
