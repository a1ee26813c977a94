"""Parameter correction by point projection (thesis Eq. 3.48-3.53), vectorized over all points.

After each fit the parameter of data point k moves to the foot point of q_k on the curve, the
root of ``f(u) = (C(u) - q_k) . C'(u)`` (Eq. 3.48), by Newton's method (Eq. 3.49) inside a bracket:

* the bracket is ``[u_bar_{k-1}, u_bar_{k+1}]`` of the previous parameters (the thesis bounds the
  search below by u_bar_{k-1} so the parameters stay monotone; the upper neighbour as well keeps a
  path that passes near itself, e.g. at the seam of a closed path or across the turns of a fan,
  from snapping to the wrong branch);
* Newton starts from the best of a few samples of the bracket (the thesis' "other starts in the
  knot span"); a step leaving the bracket is clipped, and where f' <= 0 the Gauss-Newton
  denominator |C'|^2 is used;
* it stops per point on the three tests of Sec. 3.4.1: distance <= eps1 (Eq. 3.50), cosine of the
  angle between the error and the tangent <= eps2 (Eq. 3.51), parameter step |du C'| <= eps1
  (Eq. 3.52); and the best distance seen is kept.

The end parameters stay at u_0 and u_m (the end points are fixed by the fit).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.geometry import NurbsCurve

__all__ = ["project_parameters"]


def project_parameters(curve: NurbsCurve, q: np.ndarray, u_bar: np.ndarray, *, eps1: float = 1e-6,
                       eps2: float = 1e-8, max_iterations: int = 30, samples: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Corrected parameters (M + 1,) and the point errors e_k = |C(u_bar_k) - q_k| (Eq. 3.53), mm."""
    q = np.asarray(q, dtype=float)
    u_old = np.asarray(u_bar, dtype=float)
    u0, um = curve.domain
    lo = np.concatenate(([u0], u_old[:-1]))
    hi = np.concatenate((u_old[1:], [um]))
    inner = np.arange(1, u_old.size - 1)

    # Coarse start: the best of the old parameter and `samples` points of the bracket.
    frac = np.linspace(0.0, 1.0, samples)
    cand = np.concatenate([u_old[inner, None], lo[inner, None] + (hi - lo)[inner, None] * frac], axis=1)
    pts = curve(cand.reshape(-1)).reshape(cand.shape + (q.shape[1],))
    dist = np.linalg.norm(pts - q[inner, None, :], axis=2)
    pick = np.argmin(dist, axis=1)
    u = cand[np.arange(inner.size), pick]
    best_u = u.copy()
    best_d = dist[np.arange(inner.size), pick]

    active = np.arange(inner.size)
    for _ in range(max_iterations):
        if not active.size:
            break
        k = inner[active]
        D = curve.derivatives(u[active], 2)
        r = D[0] - q[k]
        d1, d2 = D[1], D[2]
        dist = np.linalg.norm(r, axis=1)
        better = dist < best_d[active]
        best_d[active[better]] = dist[better]
        best_u[active[better]] = u[active[better]]
        f = np.sum(r * d1, axis=1)  # Eq. 3.48
        speed2 = np.sum(d1 * d1, axis=1)
        fp = speed2 + np.sum(r * d2, axis=1)  # Eq. 3.49
        with np.errstate(divide="ignore", invalid="ignore"):
            cosine = np.abs(f) / (dist * np.sqrt(speed2))
            step = -f / np.where(fp > 0, fp, speed2)
        step = np.where(np.isfinite(step), step, 0.0)
        new = np.clip(u[active] + step, lo[k], hi[k])
        moved = np.abs(new - u[active]) * np.sqrt(speed2)
        done = (dist <= eps1) | (np.nan_to_num(cosine) <= eps2) | (moved <= eps1)  # Eq. 3.50-3.52
        u[active] = new
        active = active[~done]
    # Points still active took their last step unchecked; evaluate it once.
    if active.size:
        dist = np.linalg.norm(curve(u[active]) - q[inner[active]], axis=1)
        better = dist < best_d[active]
        best_d[active[better]] = dist[better]
        best_u[active[better]] = u[active[better]]

    u_new = u_old.copy()
    u_new[inner] = best_u
    u_new = np.maximum.accumulate(u_new)  # monotone parameters (Sec. 3.4.1)
    u_new[-1] = um
    errors = np.linalg.norm(curve(u_new) - q, axis=1)
    return u_new, errors
