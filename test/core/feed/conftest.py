"""Shared checks of planned feed profiles: dense evaluation against the curve and the bounds."""
from __future__ import annotations

import numpy as np
import pytest


def _dense_times(profile, per_piece: int = 64) -> np.ndarray:
    """Times covering every piece densely, its ends and points just inside them."""
    b = profile.breaks
    inner = b[:-1, None] + (b[1:] - b[:-1])[:, None] * np.linspace(0.0, 1.0, per_piece + 1)[None, :]
    eps = 1e-9 * max(profile.duration, 1.0)
    return np.unique(np.concatenate([inner.ravel(), b[1:-1] - eps, b[1:-1] + eps, np.linspace(0, b[-1], 20001)]))


def check_planned(result, *, tol: float = 1e-9) -> dict:
    """Assert the planner's guarantees on ``result`` (a ScheduleResult); returns dense samples."""
    profile, curve = result.profile, result.curve
    t = _dense_times(profile)
    s, f, a, j = profile.evaluate(t, 3)
    S, T = curve.length, profile.duration
    # Under the envelope everywhere (linear interpolation between grid points).
    assert np.all(f <= curve.feed_at(s) * (1 + tol) + tol), "profile exceeds the constraint envelope"
    # Inside each transition, under the ladder row of the scale it was sized with, and within its A, J.
    scales = np.asarray(curve.scales)
    for seg in profile.segments:
        inside = (t >= seg.t0) & (t < seg.t1)          # at t1 the next piece applies
        if seg.kind == "cruise":
            assert np.allclose(f[inside], seg.f0, rtol=1e-9, atol=1e-9)
            continue
        k = int(np.argmin(np.abs(scales - seg.A / curve.A_max)))
        assert scales[k] * curve.A_max == pytest.approx(seg.A) and scales[k] * curve.J_max == pytest.approx(seg.J)
        row = curve.feed_at(s[inside], k)
        assert np.all(f[inside] <= row * (1 + tol) + tol), f"transition at s = {seg.s0:.4g} exceeds its ladder row"
        assert np.abs(a[inside]).max() <= seg.A * (1 + 1e-12) + 1e-9
        assert np.abs(j[inside]).max() <= seg.J * (1 + 1e-9)
    assert np.abs(a).max() <= curve.A_max * (1 + 1e-12)
    assert np.abs(j).max() <= curve.J_max * (1 + 1e-9)
    # Start from rest, stop exactly at S, monotone displacement, non-negative feed.
    assert profile.s(0.0) == 0.0 and profile.f(0.0) == 0.0
    assert profile.s(T) == S and profile.f(T) == 0.0 and profile.length == S
    assert np.all(np.diff(s) >= -1e-12) and f.min() >= -1e-9
    # Continuity of s, f, a at every break (jerk too for the smooth profile): each piece's end state
    # against the next piece's start state.
    c = profile.coefficients
    tau = np.diff(profile.breaks)[:-1, None] ** np.arange(6)
    ends = []
    for nu in range(4):
        k = np.arange(nu, 6)
        factor = np.array([np.prod(np.arange(i - nu + 1, i + 1)) for i in k], dtype=float)
        ends.append(((c[:-1, nu:] * factor) * tau[:, : 6 - nu]).sum(axis=1))
    starts = [c[1:, nu] * np.prod(np.arange(1, nu + 1)) for nu in range(4)]
    scale_f = max(f.max(), 1.0)
    assert np.abs(ends[0] - starts[0]).max(initial=0) <= 1e-12 * S + 1e-12
    assert np.abs(ends[1] - starts[1]).max(initial=0) <= 1e-9 * scale_f
    assert np.abs(ends[2] - starts[2]).max(initial=0) <= 1e-7 * curve.A_max
    if profile.shape == "smooth":
        assert np.abs(ends[3] - starts[3]).max(initial=0) <= 1e-6 * curve.J_max, "smooth profile has a jerk step"
    return {"t": t, "s": s, "f": f, "a": a, "j": j}


def accel_lower_bound(curve) -> float:
    """Time of the fastest profile under the envelope with |s''| <= A_max and no jerk limit (a
    forward/backward pass on the grid): no jerk-limited profile can be faster."""
    s = curve.s
    cap = np.minimum(curve.feed[:-1], curve.feed[1:])
    f = np.concatenate([[0.0], np.minimum(cap[:-1], cap[1:]), [0.0]])
    ds = np.diff(s)
    A = curve.A_max
    for i in range(1, s.size):
        f[i] = min(f[i], np.sqrt(f[i - 1] ** 2 + 2 * A * ds[i - 1]))
    for i in range(s.size - 2, -1, -1):
        f[i] = min(f[i], np.sqrt(f[i + 1] ** 2 + 2 * A * ds[i]))
    # Within a cell no feasible feed exceeds the cap or the crossing of the two acceleration
    # parabolas through its end feeds, so ds / that peak bounds the cell's time from below.
    peak = np.sqrt(0.5 * (f[1:] ** 2 + f[:-1] ** 2) + A * ds)
    return float(np.sum(ds / np.minimum(peak, cap)))


@pytest.fixture
def checked():
    return check_planned
