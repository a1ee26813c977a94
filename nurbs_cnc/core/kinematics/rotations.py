"""Basic rotations of the table-tilting A/C chain and their derivatives along a path.

``Rot(X, a)`` and ``Rot(Z, c)`` are the right-handed basic rotations of Eq. 4.27
(``Rot(X, a) = expm(a K_x)`` with the skew generator ``K_x``). Batched: angles (N,) give
matrices (N, 3, 3).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError

# Skew generators: d/da Rot(X, a) = Rot(X, a) K_X, and K^3 = -K for a unit axis.
K_X = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
K_Z = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])

# diag(-1, -1, 1) of Eq. 4.37-4.42: the X and Y slides carry the table, Z carries the tool.
FLIP_XY = np.array([-1.0, -1.0, 1.0])


def rot_x(a: np.ndarray) -> np.ndarray:
    """Rot(X, a) for angles (N,) [rad] -> (N, 3, 3)."""
    ca, sa = np.cos(a), np.sin(a)
    R = np.zeros(np.shape(a) + (3, 3))
    R[..., 0, 0] = 1.0
    R[..., 1, 1], R[..., 1, 2] = ca, -sa
    R[..., 2, 1], R[..., 2, 2] = sa, ca
    return R


def rot_z(c: np.ndarray) -> np.ndarray:
    """Rot(Z, c) for angles (N,) [rad] -> (N, 3, 3)."""
    cc, sc = np.cos(c), np.sin(c)
    R = np.zeros(np.shape(c) + (3, 3))
    R[..., 0, 0], R[..., 0, 1] = cc, -sc
    R[..., 1, 0], R[..., 1, 1] = sc, cc
    R[..., 2, 2] = 1.0
    return R


def rotation_jet(R: np.ndarray, K: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """A basic rotation and its 1st-3rd derivatives along the path.

    R: (N, 3, 3) rotation about a fixed unit axis with generator K (3, 3); angle: (4, N), the
    angle and its u-derivatives. Returns (4, N, 3, 3). With R' = R K theta' (Faa di Bruno):
    R'' = R (K^2 theta'^2 + K theta''), R''' = R (K^3 theta'^3 + 3 K^2 theta' theta'' + K theta''').
    """
    K2 = K @ K
    K3 = K2 @ K
    t1, t2, t3 = angle[1], angle[2], angle[3]
    jet = np.empty((4,) + R.shape)
    jet[0] = R
    jet[1] = (R @ K) * t1[:, None, None]
    jet[2] = R @ (K2 * (t1 ** 2)[:, None, None] + K * t2[:, None, None])
    jet[3] = R @ (K3 * (t1 ** 3)[:, None, None] + K2 * (3.0 * t1 * t2)[:, None, None] + K * t3[:, None, None])
    return jet


def orientation_from_rotary(A, C) -> np.ndarray:
    """Tool orientation in the workpiece frame for rotary positions A, C [rad] (Eq. 4.32).

    O = Rot(Z, -C) Rot(X, -A) [0, 0, 1]^T = [sin A sin C, sin A cos C, cos A]. A and C broadcast
    against each other; the result has shape broadcast(A, C).shape + (3,). This is what a G-code
    A/C word pair means on a table-tilting A/C machine.
    """
    A = np.asarray(A, dtype=float)
    C = np.asarray(C, dtype=float)
    for name, value in (("A", A), ("C", C)):
        if not np.all(np.isfinite(value)):
            k = int(np.argmax(~np.isfinite(value.ravel())))
            raise InputError(f"rotary position {name} (flat index {k}) is not finite; angles must be finite [rad]")
    A, C = np.broadcast_arrays(A, C)
    sa = np.sin(A)
    return np.stack([sa * np.sin(C), sa * np.cos(C), np.cos(A)], axis=-1)
