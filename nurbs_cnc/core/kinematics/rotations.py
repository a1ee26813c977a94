"""Basic rotations of the table-tilting A/C chain, applied to vectors and to their u-derivatives.

``Rot(X, a)`` and ``Rot(Z, c)`` are the right-handed basic rotations of Eq. 4.27. Each turns one
coordinate plane, so it is a complex multiplication: Rot(Z, c) maps x + i y to e^{ic} (x + i y),
Rot(X, a) maps y + i z to e^{ia} (y + i z). Along a path this makes the derivatives of R(u) v(u)
(Eq. 4.53-4.54) plain Leibniz products of the phasor's and the vector's derivatives, without
3x3 matrices or their partial derivatives.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError

# diag(-1, -1, 1) of Eq. 4.37-4.42: the X and Y slides carry the table, Z carries the tool.
FLIP_XY = np.array([-1.0, -1.0, 1.0])

# The coordinate plane (first, second) that a rotation about each axis turns.
PLANES = {"x": (1, 2), "z": (0, 1)}
_BINOMIAL = ((1,), (1, 1), (1, 2, 1), (1, 3, 3, 1))


def rotate(v: np.ndarray, axis: str, angle: np.ndarray) -> np.ndarray:
    """Rot(axis, angle) v for vectors v (N, 3) and angles (N,) [rad]; a negative angle is the inverse."""
    i, j = PLANES[axis]
    turned = np.exp(1j * angle) * (v[..., i] + 1j * v[..., j])
    out = v.copy()
    out[..., i], out[..., j] = turned.real, turned.imag
    return out


def leibniz(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Derivatives 0-3 of a product from those of its factors, (f g)^(n) = sum_k binom(n, k) f^(k) g^(n-k);
    f, g: (4, N, ...) broadcasting against each other."""
    return np.stack([sum(w * f[k] * g[n - k] for k, w in enumerate(row)) for n, row in enumerate(_BINOMIAL)])


def phasor_jet(theta: np.ndarray) -> np.ndarray:
    """e^{i theta(u)} and its 1st-3rd u-derivatives (4, N) complex, from theta's (4, N) [rad/u^k]:
    (e^{i theta})' = i theta' e^{i theta}, '' = (i theta'' - theta'^2) e^{i theta},
    ''' = (i theta''' - 3 theta' theta'' - i theta'^3) e^{i theta}."""
    t0, t1, t2, t3 = theta
    e = np.exp(1j * t0)
    return np.stack([e, 1j * t1 * e, (1j * t2 - t1 ** 2) * e, (1j * (t3 - t1 ** 3) - 3.0 * t1 * t2) * e])


def rotate_jet(v: np.ndarray, axis: str, theta: np.ndarray) -> np.ndarray:
    """(Rot(axis, theta(u)) v(u))^(n), n = 0..3, for v (4, N, 3) and theta (4, N) -> (4, N, 3)."""
    i, j = PLANES[axis]
    turned = leibniz(phasor_jet(theta), v[..., i] + 1j * v[..., j])
    out = v.copy()
    out[..., i], out[..., j] = turned.real, turned.imag
    return out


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
