"""Shared fixtures for the geometry tests: random clamped NURBS curves and geomdl twins."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.geometry import NurbsCurve

EXTREME_KNOT = dict(  # Fig. 3.25 / seed_cases.yaml extreme_knot_curve
    degree=3,
    control_points=[[0, 0], [10, 0], [20, 0], [50, 0], [0, 10], [0, 30], [20, 50], [40, 50],
                    [50, 0], [50, 30], [50, 40], [50, 50]],
    weights=[1, 1, 1, 5, 1, 1, 1, 1, 5, 1, 1, 1],
    knots=[0, 0, 0, 0, 0.40001, 0.40002, 0.40003, 0.40004, 0.40005, 0.40006, 0.40007, 0.40008,
           1, 1, 1, 1],
)


def make_random_curve(rng: np.random.Generator, degree: int, dim: int, rational: bool = True,
                      domain=(0.0, 1.0), max_multiplicity: int | None = None) -> NurbsCurve:
    """Random clamped curve with some repeated interior knots (multiplicity <= max_multiplicity)."""
    p = degree
    max_mult = p if max_multiplicity is None else max_multiplicity
    distinct = np.sort(rng.uniform(0.05, 0.95, rng.integers(1, 6)))
    mult = rng.integers(1, max_mult + 1, distinct.size)
    interior = np.repeat(distinct, mult)
    a, b = domain
    knots = a + (b - a) * np.concatenate([np.zeros(p + 1), interior, np.ones(p + 1)])
    n_basis = knots.size - p - 1
    P = rng.uniform(-50, 50, (n_basis, dim))
    w = rng.uniform(0.3, 3.0, n_basis) if rational else None
    return NurbsCurve(P, knots, p, w)


def to_geomdl(curve: NurbsCurve):
    from geomdl import NURBS

    g = NURBS.Curve(normalize_kv=False)
    g.degree = curve.degree
    g.ctrlpts = curve.control_points.tolist()
    g.weights = curve.weights.tolist()
    g.knotvector = curve.knots.tolist()
    return g


@pytest.fixture
def rng():
    return np.random.default_rng(20110101)


@pytest.fixture
def random_curve(rng):
    """``random_curve(degree, dim, rational=True, domain=(0, 1), max_multiplicity=None)``."""
    return lambda *args, **kwargs: make_random_curve(rng, *args, **kwargs)


@pytest.fixture
def geomdl_twin():
    """``geomdl_twin(curve)`` -> the same curve as a geomdl NURBS.Curve."""
    return to_geomdl


@pytest.fixture
def extreme_knot_curve() -> NurbsCurve:
    return NurbsCurve(EXTREME_KNOT["control_points"], EXTREME_KNOT["knots"], EXTREME_KNOT["degree"],
                      EXTREME_KNOT["weights"])
