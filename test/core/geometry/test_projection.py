"""Point projection by safeguarded Newton (Eq. 3.48-3.53)."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry import NurbsCurve, project_points
from nurbs_cnc.core.geometry.projection import AT_BOUND


def _normal_offsets(curve, u_true, delta, rng):
    """Points C(u) + delta n(u) with n a unit normal (perpendicular to C'(u))."""
    D = curve.derivatives(u_true, 2)
    t = D[1] / np.linalg.norm(D[1], axis=1, keepdims=True)
    if curve.dimension == 2:
        n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    else:
        n = np.cross(t, rng.normal(size=t.shape))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
    return D[0] + delta[:, None] * n


@pytest.mark.parametrize("dim", [2, 3])
def test_finds_the_foot_point_of_normal_offsets(rng, random_curve, dim):
    curve = random_curve(3, dim, max_multiplicity=1)
    u_true = np.sort(rng.uniform(0.02, 0.98, 200))
    # Offsets well inside the local radius of curvature, so the foot point is unique nearby.
    radius = 1.0 / np.maximum(curve.curvature(u_true), 1e-9)
    delta = rng.uniform(-0.2, 0.2, u_true.size) * np.minimum(radius, 5.0)
    Q = _normal_offsets(curve, u_true, delta, rng)
    u_init = np.clip(u_true + rng.uniform(-0.01, 0.01, u_true.size), 0, 1)
    r = project_points(curve, Q, u_init, monotone=False)
    assert r.all_converged
    speed = np.linalg.norm(curve(u_true, 1), axis=1)
    assert np.all(np.abs(r.u - u_true) * speed < 1e-6)  # within eps1 along the curve
    np.testing.assert_allclose(r.distance, np.abs(delta), atol=1e-6)
    np.testing.assert_allclose(r.distance, np.linalg.norm(curve(r.u) - Q, axis=1), rtol=1e-14)


def test_points_on_the_curve_converge_by_distance(random_curve, rng):
    curve = random_curve(4, 3)
    u_true = np.sort(rng.uniform(0, 1, 50))
    r = project_points(curve, curve(u_true), np.clip(u_true + 1e-3, 0, 1), monotone=False)
    assert np.all(r.distance <= 1e-6)


def test_restarts_recover_from_a_start_at_a_distance_maximum():
    # Three quarters of a circle of radius 10; the data point lies outside it at 200 degrees and
    # the start is the antipode (20 degrees), where f = 0 but the distance is a maximum (f' < 0).
    R, s = 10.0, np.sqrt(0.5)
    P = [[R, 0], [R, R], [0, R], [-R, R], [-R, 0], [-R, -R], [0, -R]]
    arc = NurbsCurve(P, [0, 0, 0, 1 / 3, 1 / 3, 2 / 3, 2 / 3, 1, 1, 1], 2, [1, s, 1, s, 1, s, 1])
    angle = np.radians(200.0)
    q = 1.5 * R * np.array([[np.cos(angle), np.sin(angle)]])
    # Parameter of the antipode: bisect the angle along the curve.
    u = np.linspace(0, 1, 200001)
    pts = arc(u)
    start = u[[np.argmin(np.abs(np.arctan2(pts[:, 1], pts[:, 0]) - np.radians(20)))]]
    u_foot = u[np.argmin(np.abs(np.arctan2(pts[:, 1], pts[:, 0]) - (angle - 2 * np.pi)))]
    r = project_points(arc, q, start, monotone=False)
    assert r.converged[0] and r.starts[0] > 1
    assert r.distance[0] == pytest.approx(0.5 * R, abs=1e-9)
    assert r.u[0] == pytest.approx(u_foot, abs=1e-4)


def test_point_beyond_the_end_projects_to_the_bound():
    line = NurbsCurve([[0, 0], [5, 0], [10, 0]], [0, 0, 0, 1, 1, 1], 2)
    r = project_points(line, [[12.0, 1.0], [-3.0, 0.0]], [0.9, 0.1], monotone=False)
    np.testing.assert_allclose(r.u, [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(r.distance, [np.hypot(2, 1), 3.0], atol=1e-12)
    assert np.all(r.status == AT_BOUND)


def test_monotone_bounds_keep_parameters_ordered(rng):
    # A closed-ish loop: points near the start and the end of the curve are close in space;
    # with monotone bounds no parameter may fall back to an earlier branch.
    theta = np.linspace(0, 1.9 * np.pi, 9)
    P = np.stack([10 * np.cos(theta), 10 * np.sin(theta)], axis=1)
    U = np.concatenate([[0] * 4, np.linspace(0, 1, 7)[1:-1], [1] * 4])
    curve = NurbsCurve(P, U, 3)
    u_true = np.linspace(0, 1, 60)
    Q = curve(u_true) + rng.normal(scale=0.05, size=(60, 2))
    r = project_points(curve, Q, u_true)
    assert np.all(np.diff(r.u) >= 0)
    assert np.all(r.distance < 0.3)
    # Explicit bounds are honoured.
    lo = np.full(60, 0.5)
    r2 = project_points(curve, Q, np.maximum(u_true, 0.5), lower=lo, monotone=False)
    assert np.all(r2.u >= 0.5)


def test_bad_inputs_name_the_item(random_curve):
    curve = random_curve(3, 2)
    with pytest.raises(InputError, match=r"points must have shape \(M, 2\) for a 2-D curve, got \(3, 3\)"):
        project_points(curve, np.zeros((3, 3)), [0.1, 0.2, 0.3])
    Q = np.zeros((3, 2))
    Q[1, 0] = np.nan
    with pytest.raises(InputError, match=r"points\[1, 0\] = nan is not finite"):
        project_points(curve, Q, [0.1, 0.2, 0.3])
    with pytest.raises(InputError, match=r"u_init must have shape \(3,\)"):
        project_points(curve, np.zeros((3, 2)), [0.1, 0.2])
    with pytest.raises(DomainError, match=r"u_init\[2\] = 1.5 is outside the curve domain"):
        project_points(curve, np.zeros((3, 2)), [0.1, 0.2, 1.5])
    with pytest.raises(InputError, match=r"point 1: lower bound 0.9 > upper bound 0.5"):
        project_points(curve, np.zeros((2, 2)), [0.1, 0.2], lower=[0, 0.9], upper=[1, 0.5])
    with pytest.raises(InputError, match="eps1 must be finite and > 0"):
        project_points(curve, np.zeros((1, 2)), [0.1], eps1=0)
