"""Knot insertion (Eq. 3.26-3.28) and node insertion (Eq. 3.23-3.25) leave the curve unchanged."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry import NurbsCurve, insert_knot, insert_knot_arrays, insert_node, node_insertion_knot


def _same_curve(a: NurbsCurve, b: NurbsCurve, u, tol=1e-12):
    scale = max(1.0, np.abs(a.control_points).max())
    np.testing.assert_allclose(b(u), a(u), rtol=0, atol=tol * scale)


@pytest.mark.parametrize("p", [1, 2, 3, 4, 5])
def test_knot_insertion_keeps_the_curve(rng, random_curve, p):
    for rational in (False, True):
        curve = random_curve(p, 3, rational=rational, domain=(-1.0, 3.0), max_multiplicity=max(p - 1, 1))
        u = np.linspace(*curve.domain, 1001)
        interior = curve.knots[p + 1:-p - 1]
        for u_hat in [*rng.uniform(-0.99, 2.99, 3), *interior[:1]]:
            if np.count_nonzero(curve.knots == u_hat) >= p:
                continue
            refined = insert_knot(curve, u_hat)
            assert refined.n_control_points == curve.n_control_points + 1
            assert refined.knots.size == curve.knots.size + 1
            assert np.count_nonzero(refined.knots == u_hat) == np.count_nonzero(curve.knots == u_hat) + 1
            assert refined.is_rational == curve.is_rational
            _same_curve(curve, refined, u)
            curve = refined


def test_knot_insertion_matches_geomdl(random_curve, geomdl_twin):
    from geomdl import operations

    curve = random_curve(3, 2, max_multiplicity=1)
    g = geomdl_twin(curve)
    operations.insert_knot(g, [0.37], [1])
    ours = insert_knot(curve, 0.37)
    np.testing.assert_allclose(ours.knots, g.knotvector, atol=1e-15)
    np.testing.assert_allclose(ours.weights, g.weights, rtol=1e-13)
    np.testing.assert_allclose(ours.control_points, g.ctrlpts, rtol=1e-12, atol=1e-12)


def test_repeated_insertion_up_to_multiplicity_p(random_curve):
    curve = random_curve(3, 2, max_multiplicity=1)
    u = np.linspace(*curve.domain, 501)
    thrice = insert_knot(curve, 0.123, times=3)
    assert np.count_nonzero(thrice.knots == 0.123) == 3
    _same_curve(curve, thrice, u)
    # At multiplicity p the curve passes through a control point at the knot (C^0 joint).
    assert np.min(np.linalg.norm(thrice.control_points - curve(0.123), axis=1)) < 1e-12
    with pytest.raises(InputError, match=r"knot u = 0.123 already has multiplicity 3 = p"):
        insert_knot(thrice, 0.123)


def test_knot_arrays_variant_on_homogeneous_points(random_curve):
    curve = random_curve(4, 3)
    U, Pw = insert_knot_arrays(curve.knots, 4, curve.homogeneous_control_points, 0.61)
    w = Pw[:, -1]
    again = NurbsCurve(Pw[:, :-1] / w[:, None], U, 4, w)
    _same_curve(curve, again, np.linspace(0, 1, 333))


def test_knot_outside_domain_is_rejected(random_curve):
    curve = random_curve(3, 2)
    for bad in (0.0, 1.0, -0.5, np.nan):
        with pytest.raises(DomainError, match=r"strictly inside the domain \(0.0, 1.0\)"):
            insert_knot(curve, bad)


@pytest.mark.parametrize("p", [2, 3, 5])
def test_node_insertion_places_a_node_at_u_star(rng, random_curve, p):
    curve = random_curve(p, 3, max_multiplicity=1)
    u = np.linspace(0, 1, 777)
    for u_star in rng.uniform(0.01, 0.99, 12):
        refined = insert_node(curve, u_star)
        assert refined.n_control_points == curve.n_control_points + 1
        assert np.min(np.abs(refined.nodes() - u_star)) < 1e-13  # t_{k+1} = u* (Eq. 3.25)
        _same_curve(curve, refined, u)


def test_node_insertion_where_the_nearest_node_lies_above_u_star():
    # Uniform cubic knots: nodes at 0, 1/6, 1/2, 5/6... Eq. 3.24's nearest node k for u* just below
    # a node would give u_hat < u_{k+1}; the bracketing node must be used instead.
    U = [0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1]
    curve = NurbsCurve(np.random.default_rng(1).normal(size=(7, 2)), U, 3)
    t = curve.nodes()
    u_star = t[3] - 0.01
    u_hat = node_insertion_knot(U, 3, u_star)
    refined = insert_node(curve, u_star)
    assert np.min(np.abs(refined.nodes() - u_star)) < 1e-14
    assert U[3] <= u_hat <= U[3 + 4]
    _same_curve(curve, refined, np.linspace(0, 1, 401))


def test_node_outside_domain_is_rejected(random_curve):
    with pytest.raises(DomainError, match=r"node position u\* = 1.0 must lie strictly inside"):
        insert_node(random_curve(3, 2), 1.0)
