"""Contour error of an X-Y motion (Eq. 4.95) and the exact distance it approximates.

    eps_c = -E_x sin(phi) + E_y cos(phi)                                           (Eq. 4.95)

E = reference - actual is the tracking error and phi the angle of the reference tangent with the
x axis: eps_c is the component of E along the path's left normal, positive when the tool lies to
the right of the path. It equals the distance to the path up to O(|E|^2 kappa).
"""
from __future__ import annotations

import numpy as np
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry.polyline import polyline_distance

__all__ = ["contour_error", "path_distance"]


def _xy(values, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2:
        raise InputError(f"{name} must have shape (N, 2) [x, y], got {array.shape}")
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        raise InputError(f"{name}[{bad[0][0]}] is not finite: {array[bad[0][0]].tolist()}")
    return array


def contour_error(reference, actual, tangent=None) -> np.ndarray:
    """Eq. 4.95 per sample, (N,).

    ``reference``, ``actual``: (N, 2) positions [mm]; ``tangent``: (N, 2) reference velocity or
    any tangent vector (default: central differences of ``reference``). Where the tangent
    vanishes (the path at rest) the nearest sample's direction is used.
    """
    ref = _xy(reference, "reference")
    act = _xy(actual, "actual")
    if act.shape != ref.shape:
        raise InputError(f"actual has shape {act.shape}, reference {ref.shape}; they must match")
    if tangent is None:
        tan = np.gradient(ref, axis=0) if ref.shape[0] > 1 else np.zeros_like(ref)
    else:
        tan = _xy(tangent, "tangent")
        if tan.shape != ref.shape:
            raise InputError(f"tangent has shape {tan.shape}, reference {ref.shape}; they must match")
    norm = np.hypot(tan[:, 0], tan[:, 1])
    scale = np.max(norm) if norm.size else 0.0
    moving = norm > 1e-12 * scale if scale > 0.0 else np.zeros(norm.shape, dtype=bool)
    if not moving.any():
        raise InputError("contour error needs a path direction: the reference tangent is zero everywhere")
    idx = np.flatnonzero(moving)
    # nearest moving sample for each sample
    pos = np.searchsorted(idx, np.arange(norm.size))
    lo = idx[np.clip(pos - 1, 0, idx.size - 1)]
    hi = idx[np.clip(pos, 0, idx.size - 1)]
    k = np.arange(norm.size)
    nearest = np.where(np.abs(k - lo) <= np.abs(hi - k), lo, hi)
    unit = tan[nearest] / norm[nearest, None]          # (cos phi, sin phi)
    e = ref - act
    return -e[:, 0] * unit[:, 1] + e[:, 1] * unit[:, 0]


def path_distance(path, points) -> np.ndarray:
    """Distance [mm] from each of ``points`` (N, 2) to the polyline ``path`` (M, 2).

    Exact for the polyline, whatever its edge lengths
    (:func:`~nurbs_cnc.core.geometry.polyline.polyline_distance`); sample a curved path densely
    (spacing well below the errors measured) so the polyline stands for the curve.
    """
    p = _xy(path, "path")
    x = _xy(points, "points")
    if p.shape[0] < 2:
        raise InputError("path needs at least 2 points")
    return polyline_distance(p, x)
