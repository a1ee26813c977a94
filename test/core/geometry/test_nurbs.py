"""NurbsCurve against geomdl (an independent NURBS library) and analytic cases (Eq. 3.1-3.17, 3.68)."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry import NurbsCurve


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("p", [1, 2, 3, 4, 5])
def test_evaluation_and_derivatives_match_geomdl(rng, random_curve, geomdl_twin, p, dim):
    for _ in range(3):
        curve = random_curve(p, dim, domain=(-1.5, 2.5))
        g = geomdl_twin(curve)
        u0, um = curve.domain
        u = np.concatenate([[u0, um], rng.uniform(u0, um, 40)])
        ours = curve.derivatives(u, order=3)
        assert ours.shape == (4, u.size, dim)
        ref = np.array([g.derivatives(float(x), order=3) for x in u]).transpose(1, 0, 2)
        for k in range(4):
            scale = max(1.0, np.abs(ref[k]).max())
            np.testing.assert_allclose(ours[k], ref[k], rtol=0, atol=1e-9 * scale,
                                       err_msg=f"derivative {k}, degree {p}")
        np.testing.assert_allclose(curve(u), ref[0], rtol=0, atol=1e-9 * max(1, np.abs(ref[0]).max()))
        for k in (1, 2, 3):
            np.testing.assert_allclose(curve(u, nu=k), ours[k], rtol=1e-13, atol=1e-13)


def test_clamped_ends_interpolate_first_and_last_control_point(random_curve):
    for p in (1, 3, 5):
        curve = random_curve(p, 3)
        u0, um = curve.domain
        np.testing.assert_allclose(curve(u0), curve.control_points[0], atol=1e-12)
        np.testing.assert_allclose(curve(um), curve.control_points[-1], atol=1e-12)


def test_bspline_fast_path_equals_rational_path_with_uniform_weights(random_curve, rng):
    # Equal weights cancel in Eq. 3.1: the same curve through the quotient rule.
    plain = random_curve(4, 3, rational=False)
    scaled = NurbsCurve(plain.control_points, plain.knots, 4, np.full(plain.n_control_points, 2.5))
    assert not plain.is_rational and scaled.is_rational
    u = rng.uniform(*plain.domain, 300)
    a, b = plain.derivatives(u, 3), scaled.derivatives(u, 3)
    for k in range(4):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-11, atol=1e-10 * np.abs(a[k]).max())


def test_derivatives_beyond_degree_are_zero(random_curve):
    curve = random_curve(2, 2)
    D = curve.derivatives(np.linspace(*curve.domain, 7), order=4)
    assert D.shape == (5, 7, 2)
    # For a non-rational quadratic the 3rd and 4th derivatives vanish.
    plain = NurbsCurve(curve.control_points, curve.knots, 2)
    np.testing.assert_array_equal(plain.derivatives([0.3, 0.6], 4)[3:], 0.0)


def test_scalar_and_array_shapes(random_curve):
    curve = random_curve(3, 3)
    assert curve(0.5).shape == (3,)
    assert curve([0.5]).shape == (1, 3)
    assert curve.derivatives(0.5, 2).shape == (3, 3)
    assert curve.derivatives([0.1, 0.5], 2).shape == (3, 2, 3)
    assert isinstance(curve.curvature(0.5), float)
    one_d = NurbsCurve([[0.0], [1.0], [3.0]], [0, 0, 0, 1, 1, 1], 2)
    assert one_d.dimension == 1 and one_d(1.0).tolist() == [3.0]


def test_curvature_of_exact_rational_circle():
    # Quarter circle of radius R as a rational quadratic: weights 1, cos(45 deg), 1.
    R = 7.5
    s = np.sqrt(0.5)
    arc = NurbsCurve([[R, 0], [R, R], [0, R]], [0, 0, 0, 1, 1, 1], 2, [1, s, 1])
    u = np.linspace(0, 1, 101)
    np.testing.assert_allclose(np.linalg.norm(arc(u), axis=1), R, rtol=1e-14)
    np.testing.assert_allclose(arc.curvature(u), 1 / R, rtol=1e-12)
    # The same circle tilted into 3-D: curvature is invariant under rotation.
    Q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
    P3 = np.hstack([arc.control_points, np.zeros((3, 1))]) @ Q.T
    arc3 = NurbsCurve(P3, arc.knots, 2, arc.weights)
    np.testing.assert_allclose(arc3.curvature(u), 1 / R, rtol=1e-12)
    # A straight line has zero curvature; a stationary point gives inf.
    line = NurbsCurve([[0, 0, 0], [1, 1, 1], [3, 3, 3]], [0, 0, 0, 1, 1, 1], 2)
    np.testing.assert_allclose(line.curvature(u), 0.0, atol=1e-15)
    cusp = NurbsCurve([[0, 0], [1, 0], [1, 0], [1, 1]], [0, 0, 0, 0.5, 1, 1, 1], 2)
    assert cusp.curvature(0.5) == np.inf


def test_curvature_needs_2d_or_3d(random_curve):
    with pytest.raises(InputError, match="2-D or 3-D curve, this one is 4-D"):
        random_curve(3, 4).curvature(0.5)


def test_nodes_are_knot_averages():
    U = [0, 0, 0, 0, 0.2, 0.6, 1, 1, 1, 1]
    curve = NurbsCurve(np.zeros((6, 2)), U, 3)
    expected = [np.mean(U[i + 1:i + 4]) for i in range(6)]  # Eq. 3.23
    np.testing.assert_allclose(curve.nodes(), expected, atol=1e-15)
    assert curve.nodes()[0] == 0 and curve.nodes()[-1] == 1


def test_immutable(random_curve):
    curve = random_curve(3, 2)
    with pytest.raises(AttributeError):
        curve.degree = 4
    with pytest.raises(AttributeError, match="immutable"):
        curve._p = 4
    for array in (curve.control_points, curve.knots, curve.weights):
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_domain_errors_state_the_domain(random_curve):
    curve = random_curve(3, 2, domain=(2.0, 5.0))
    with pytest.raises(DomainError, match=r"u\[2\] = 5.1 is outside the curve domain \[2.0, 5.0\]"):
        curve([2.0, 3.0, 5.1])
    with pytest.raises(DomainError, match=r"u = 1.0 is outside"):
        curve.derivatives(1.0)
    # Rounding slack is clipped onto the domain.
    np.testing.assert_allclose(curve(5.0 + 1e-13), curve.control_points[-1], atol=1e-12)
    with pytest.raises(InputError, match=r"u\[1\] = inf is not finite"):
        curve([3.0, np.inf])
    with pytest.raises(InputError, match="nu must be an integer >= 0"):
        curve(3.0, nu=-1)


def test_bad_construction_inputs_name_the_item():
    U = [0, 0, 0, 0.5, 1, 1, 1]
    P = np.zeros((4, 2))
    with pytest.raises(InputError, match=r"weights\[2\] = -1.0 must be finite and > 0"):
        NurbsCurve(P, U, 2, [1, 1, -1, 1])
    with pytest.raises(InputError, match=r"weights\[0\] = 0.0 must be"):
        NurbsCurve(P, U, 2, [0, 1, 1, 1])
    with pytest.raises(InputError, match=r"weights\[3\] = nan"):
        NurbsCurve(P, U, 2, [1, 1, 1, np.nan])
    with pytest.raises(InputError, match=r"weights must have shape \(4,\)"):
        NurbsCurve(P, U, 2, [1, 1, 1])
    bad = P.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match=r"control_points\[2, 1\] = nan is not finite"):
        NurbsCurve(bad, U, 2)
    with pytest.raises(InputError, match=r"expected n \+ p \+ 2 = 8 for n \+ 1 = 5 control points"):
        NurbsCurve(np.zeros((5, 2)), U, 2)
    with pytest.raises(InputError, match=r"degree must be >= 1, got 0"):
        NurbsCurve(P, U, 0)
    with pytest.raises(InputError, match=r"shape \(n \+ 1, d\)"):
        NurbsCurve(np.zeros(4), U, 2)
    with pytest.raises(InputError, match=r"knots\[4\] = 0.2 < knots\[3\] = 0.5"):
        NurbsCurve(np.zeros((5, 2)), [0, 0, 0, 0.5, 0.2, 1, 1, 1], 2)
