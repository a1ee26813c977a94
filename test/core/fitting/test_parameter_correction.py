"""Point projection / parameter correction (Eq. 3.48-3.53) against a brute-force foot point."""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from nurbs_cnc.core.fitting.parameter_correction import project_parameters
from nurbs_cnc.core.geometry import NurbsCurve


def test_foot_points_of_offset_points(rng):
    U = np.concatenate([np.zeros(4), np.linspace(0.1, 0.9, 9), np.ones(4)])
    P = np.column_stack([np.linspace(0, 100, 13), 10 * np.sin(np.linspace(0, 3, 13)), np.zeros(13)])
    c = NurbsCurve(P, U, 3)
    u_true = np.concatenate([[0.0], np.sort(rng.uniform(0.02, 0.98, 48)), [1.0]])
    D = c.derivatives(u_true, 1)
    normal = np.column_stack([-D[1][:, 1], D[1][:, 0], np.zeros(50)])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    offset = rng.uniform(-0.05, 0.05, 50)
    offset[[0, -1]] = 0
    q = D[0] + offset[:, None] * normal
    # Start within 40 % of the gap to the neighbours (the bracket is the neighbours' old parameters).
    gap = np.minimum(np.diff(u_true, prepend=-1.0), np.diff(u_true, append=2.0))
    guess = u_true + 0.4 * gap * rng.uniform(-1, 1, 50)
    guess[[0, -1]] = [0, 1]
    u, e = project_parameters(c, q, guess)
    np.testing.assert_allclose(u[1:-1], u_true[1:-1], atol=1e-7)
    np.testing.assert_allclose(e, np.abs(offset), atol=1e-8)
    # Independent check: bounded scalar minimization of the distance for a few points.
    for k in (5, 20, 33):
        ref = minimize_scalar(lambda x: np.sum((c(x) - q[k]) ** 2), bounds=(u_true[k] - 0.02, u_true[k] + 0.02),
                              method="bounded", options={"xatol": 1e-12})
        assert abs(u[k] - ref.x) < 1e-6
    assert np.all(np.diff(u) >= 0)


def test_ends_stay_put_and_errors_never_increase(rng):
    U = np.concatenate([np.zeros(4), [0.3, 0.6], np.ones(4)])
    c = NurbsCurve(rng.normal(scale=20, size=(6, 3)), U, 3)
    u0 = np.linspace(0, 1, 30)
    q = c(u0) + rng.normal(scale=0.5, size=(30, 3))
    u, e = project_parameters(c, q, u0)
    assert u[0] == 0.0 and u[-1] == 1.0
    before = np.linalg.norm(c(u0) - q, axis=1)
    assert np.all(e[1:-1] <= before[1:-1] + 1e-12)
