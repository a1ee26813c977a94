"""Point projection onto a curve by safeguarded Newton iteration (Sec. 3.4.1, Eq. 3.48-3.53).

For data points q_k the foot parameters solve f(u) = (C(u) - q_k) . C'(u) = 0 (Eq. 3.48) with
Newton steps (Eq. 3.49), all points at once. An iteration stops when

1. the point is on the curve: |C(u) - q| <= eps1 (Eq. 3.50),
2. the cosine between C(u) - q and C'(u) is <= eps2 (Eq. 3.51), or
3. the parameter no longer moves: |du| |C'(u)| <= eps1 (Eq. 3.52, as in Piegl & Tiller).

A start fails when Newton heads for a maximum (f' <= 0), runs out of iterations, or keeps
pushing out through a bound. Failed points are restarted (Sec. 3.4.1) from other starts inside
their knot span, then in the neighbouring spans (next first, then previous, alternating outward),
until one converges; where none does, the parameter with the smallest distance seen anywhere
during the search is returned (Eq. 3.53 is evaluated there).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry.basis import check_parameters
from nurbs_cnc.core.geometry.nurbs import NurbsCurve

__all__ = ["ProjectionResult", "project_points", "FAILED", "ON_CURVE", "PERPENDICULAR", "STALLED", "AT_BOUND"]

# Status codes, per point.
FAILED = 0         # no start converged: best distance seen
ON_CURVE = 1       # Eq. 3.50
PERPENDICULAR = 2  # Eq. 3.51
STALLED = 3        # Eq. 3.52
AT_BOUND = 4       # the minimum over [lower, upper] is at a bound (f points outward there)

_RESTART_FRACTIONS = (0.5, 0.25, 0.75)


@dataclass(frozen=True)
class ProjectionResult:
    """Outcome of :func:`project_points`; arrays of shape (M,).

    ``u`` the foot parameters, ``distance`` the point errors e_k = |C(u_k) - q_k| (Eq. 3.53, mm),
    ``status`` one of FAILED, ON_CURVE, PERPENDICULAR, STALLED, AT_BOUND, ``iterations`` the
    Newton iterations spent per point (all starts), ``starts`` the number of starts tried.
    """

    u: np.ndarray
    distance: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    starts: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        """True where a convergence test (or a bound minimum) ended the search."""
        return self.status != FAILED

    @property
    def all_converged(self) -> bool:
        return bool(np.all(self.status != FAILED))


def _newton(curve, Q, u, lo, hi, eps1, eps2, max_iterations):
    """Vectorized safeguarded Newton from starts ``u``; returns (u, distance, status, iterations,
    best_u, best_distance)."""
    m = u.size
    u = u.copy()
    status = np.full(m, FAILED)
    iterations = np.zeros(m, dtype=int)
    best_u = u.copy()
    best_d = np.full(m, np.inf)
    dist = np.full(m, np.inf)
    pushed = np.zeros(m, dtype=bool)  # last step was clipped onto a bound
    live = np.ones(m, dtype=bool)
    for _ in range(max_iterations + 1):
        idx = np.flatnonzero(live)
        if idx.size == 0:
            break
        D = curve.derivatives(u[idx], 2)
        r = D[0] - Q[idx]
        d = np.linalg.norm(r, axis=1)
        dist[idx] = d
        better = d < best_d[idx]
        best_d[idx[better]] = d[better]
        best_u[idx[better]] = u[idx[better]]
        c1 = D[1]
        speed = np.linalg.norm(c1, axis=1)
        f = np.einsum("ij,ij->i", r, c1)                           # Eq. 3.48
        df = np.einsum("ij,ij->i", c1, c1) + np.einsum("ij,ij->i", r, D[2])  # Eq. 3.49
        with np.errstate(divide="ignore", invalid="ignore"):
            cosine = np.abs(f) / (d * speed)
            step = -f / df
        on_curve = d <= eps1                                       # Eq. 3.50
        # Eq. 3.51 also holds at a distance maximum; only a minimum (f' > 0) is a foot point.
        perpendicular = ~on_curve & (cosine <= eps2) & (df > 0)
        done = on_curve | perpendicular
        status[idx[on_curve]] = ON_CURVE
        status[idx[perpendicular]] = PERPENDICULAR
        # Heading for a maximum of the distance (or a stationary parameterization): this start fails.
        diverging = ~done & ~(df > 0)
        new_u = u[idx] + np.where(diverging | done, 0.0, step)
        clipped = np.clip(new_u, lo[idx], hi[idx])
        out = ~done & ~diverging & (clipped != new_u)
        # A second push through the same bound: the constrained minimum is at the bound.
        at_bound = out & pushed[idx] & (u[idx] == clipped)
        status[idx[at_bound]] = AT_BOUND
        stalled = ~done & ~diverging & ~at_bound & (np.abs(clipped - u[idx]) * speed <= eps1)  # Eq. 3.52
        status[idx[stalled]] = STALLED
        pushed[idx] = out
        # Stopped points keep the evaluated parameter, so u and its distance stay consistent.
        stop = done | at_bound | diverging | stalled
        u[idx] = np.where(stop, u[idx], clipped)
        iterations[idx[~stop]] += 1
        live[idx[stop]] = False
    if np.any(live):  # out of iterations: the last iterate was never checked
        idx = np.flatnonzero(live)
        d = np.linalg.norm(curve(u[idx]) - Q[idx], axis=1)
        dist[idx] = d
        better = d < best_d[idx]
        best_d[idx[better]] = d[better]
        best_u[idx[better]] = u[idx[better]]
    return u, dist, status, iterations, best_u, best_d


def _restart_starts(breaks, u_start, lo, hi, max_spans):
    """Candidate starts per point, shape (M, C): fractions of its span, then neighbours outward."""
    span = np.clip(np.searchsorted(breaks, u_start, side="right") - 1, 0, breaks.size - 2)
    offsets = [0]
    for k in range(1, max_spans + 1):
        offsets += [k, -k]
    cols = []
    for off in offsets:
        j = span + off
        valid = (j >= 0) & (j <= breaks.size - 2)
        jj = np.clip(j, 0, breaks.size - 2)
        for frac in _RESTART_FRACTIONS:
            x = breaks[jj] + frac * (breaks[jj + 1] - breaks[jj])
            ok = valid & (x >= lo) & (x <= hi)
            cols.append(np.where(ok, x, np.nan))
    return np.stack(cols, axis=1)


def _project(curve, Q, u_init, lo, hi, eps1, eps2, max_iterations, max_spans):
    u, dist, status, iters, best_u, best_d = _newton(curve, Q, u_init, lo, hi, eps1, eps2, max_iterations)
    starts = np.ones(u.size, dtype=int)
    # The bound-minimum of the first start is kept as a candidate but restarts look for an
    # interior foot point too.
    todo = np.flatnonzero((status == FAILED) | (status == AT_BOUND))
    if todo.size:
        candidates = _restart_starts(curve.breakpoints(), u_init[todo], lo[todo], hi[todo], max_spans)
        open_ = np.ones(todo.size, dtype=bool)
        for col in range(candidates.shape[1]):
            sel = open_ & np.isfinite(candidates[:, col])
            if not sel.any():
                continue
            k = todo[sel]
            u2, d2, s2, it2, bu2, bd2 = _newton(curve, Q[k], candidates[sel, col], lo[k], hi[k],
                                                eps1, eps2, max_iterations)
            iters[k] += it2
            starts[k] += 1
            better = bd2 < best_d[k]
            best_d[k[better]] = bd2[better]
            best_u[k[better]] = bu2[better]
            found = (s2 != FAILED) & (s2 != AT_BOUND)
            u[k[found]], dist[k[found]], status[k[found]] = u2[found], d2[found], s2[found]
            open_[np.flatnonzero(sel)[found]] = False
            if not open_.any():
                break
    # Where nothing converged, or a converged local minimum is worse than a point seen elsewhere,
    # take the best distance seen.
    worse = best_d < dist - eps1
    u[worse] = best_u[worse]
    dist[worse] = best_d[worse]
    status[worse] = np.where((u[worse] == lo[worse]) | (u[worse] == hi[worse]), AT_BOUND, FAILED)
    return u, dist, status, iters, starts


def project_points(curve: NurbsCurve, points, u_init, *, lower=None, upper=None, monotone: bool = True,
                   eps1: float = 1e-6, eps2: float = 1e-8, max_iterations: int = 20,
                   max_spans: int = 2) -> ProjectionResult:
    """Foot parameters of ``points`` on ``curve`` (Eq. 3.48-3.53).

    Parameters
    ----------
    curve : NurbsCurve of dimension d.
    points : array_like, shape (M, d)
        Data points q_k, mm.
    u_init : array_like, shape (M,)
        Initial parameters (e.g. chord-length parameters or the previous fit's).
    lower, upper : array_like, shape (M,), optional
        Search bounds. Defaults: ``upper = u_m``; ``lower = u_init[k-1]`` (u_0 for k = 0) when
        ``monotone``, else u_0 -- the bounds [u_{k-1}, u_m] of Sec. 3.4.1.
    monotone : bool
        Data points are ordered along the curve: after the vectorized solve, any u_k that fell
        below u_{k-1} is re-projected with lower bound u_{k-1}, so the result is non-decreasing.
    eps1 : float
        Distance tolerance, mm (Eq. 3.50; also the parameter-change test, Eq. 3.52).
    eps2 : float
        Cosine tolerance (Eq. 3.51).
    max_iterations : int
        Newton iterations per start.
    max_spans : int
        How many knot spans on each side of the start's span the restarts may visit.
    """
    Q = np.array(points, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != curve.dimension:
        raise InputError(f"points must have shape (M, {curve.dimension}) for a {curve.dimension}-D curve, got {Q.shape}")
    bad = np.argwhere(~np.isfinite(Q))
    if bad.size:
        i, j = bad[0]
        raise InputError(f"points[{i}, {j}] = {float(Q[i, j])} is not finite")
    u0 = check_parameters(u_init, curve.domain, "u_init")
    if u0.shape != (Q.shape[0],):
        raise InputError(f"u_init must have shape ({Q.shape[0]},) (one per point), got {u0.shape}")
    for name, value in (("eps1", eps1), ("eps2", eps2)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name} must be finite and > 0, got {value!r}")
    a, b = curve.domain
    hi = np.full(u0.size, b) if upper is None else check_parameters(upper, curve.domain, "upper")
    if lower is not None:
        lo = check_parameters(lower, curve.domain, "lower")
    elif monotone:
        lo = np.concatenate(([a], u0[:-1]))
    else:
        lo = np.full(u0.size, a)
    if lo.shape != u0.shape or hi.shape != u0.shape:
        raise InputError(f"lower and upper must have shape ({u0.size},), got {lo.shape} and {hi.shape}")
    wrong = np.flatnonzero(lo > hi)
    if wrong.size:
        k = wrong[0]
        raise InputError(f"point {k}: lower bound {float(lo[k])!r} > upper bound {float(hi[k])!r}")
    start = np.clip(u0, lo, hi)
    u, dist, status, iters, starts = _project(curve, Q, start, lo, hi, eps1, eps2, max_iterations, max_spans)
    if monotone:
        # Repair passes: a point projected below its predecessor's new parameter is re-projected
        # with that parameter as its lower bound.
        for _ in range(8):
            k = np.flatnonzero(u[1:] < u[:-1]) + 1
            if k.size == 0:
                break
            lo2 = np.minimum(u[k - 1], hi[k])
            u2, d2, s2, i2, n2 = _project(curve, Q[k], np.maximum(start[k], lo2), lo2, hi[k], eps1, eps2,
                                          max_iterations, max_spans)
            u[k], dist[k], status[k] = u2, d2, s2
            iters[k] += i2
            starts[k] += n2
        if np.any(u[1:] < u[:-1]):
            # Chains longer than the repair passes: force order and report the distances there.
            fixed = np.maximum.accumulate(u)
            moved = fixed != u
            u = fixed
            dist[moved] = np.linalg.norm(curve(u[moved]) - Q[moved], axis=1)
            status[moved] = FAILED
    return ProjectionResult(u=u, distance=dist, status=status, iterations=iters, starts=starts)
