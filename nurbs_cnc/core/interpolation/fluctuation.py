"""Feed-fluctuation statistics of an interpolated tool reference (thesis Sec. 4.7, Eq. 4.93-4.94).

The feed of the reference positions x_k (k = 0..N_t - 1, one per Ts) is estimated exactly as the
thesis does: central differences of every axis (Eq. 4.93) and the norm of the result; its
acceleration and jerk by further central differences of that feed (Eq. 4.94).

The fluctuation is compared with the *commanded* feed measured the same way, by Eq. 4.93 applied
to the commanded displacement s_k: the central difference has an O(Ts^2 J) error of its own
(about 0.017 % at 50 mm/s with J = 5e4 mm/s^3), which then cancels and only the interpolator's
error remains. It is expressed in percent of the reference feed - by default the largest
commanded feed, i.e. the programmed feed of a constant-feed move - rather than of the local
commanded feed, which goes to 0 at the ends of the move and would turn rounding into percent.

At a turn much sharper than the feed step (radius comparable to V Ts) Eq. 4.93 itself sees the
chord instead of the arc: the estimate is low by about (V Ts kappa)^2 / 6 for any interpolator,
exact or not (0.017 % at kappa = 0.4 1/mm, 50 mm/s, 1 ms; tens of percent at kappa = 20 1/mm).
Passing ``reference_positions`` - the positions of the exact arc-length interpolation
(:func:`~nurbs_cnc.core.geometry.arc_length_inverse`) - compares the estimate with the same estimate of the exact
motion instead, which leaves only the interpolator's error.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["FeedFluctuation", "central_difference", "feed_fluctuation"]


def central_difference(x: np.ndarray, Ts: float) -> np.ndarray:
    """(x_{k+1} - x_{k-1}) / (2 Ts) along axis 0 for k = 1..N-2 (Eq. 4.93); shape (N - 2, ...)."""
    return (x[2:] - x[:-2]) / (2.0 * Ts)


@dataclass(frozen=True)
class FeedFluctuation:
    """Estimated feed of a reference and its deviation from the commanded feed.

    Attributes
    ----------
    Ts : float
        Sampling period, s.
    feed : ndarray, shape (N - 2,)
        ds_hat/dt at samples k = 1..N-2 (Eq. 4.93-4.94), mm/s.
    commanded : ndarray, shape (N - 2,)
        The commanded feed at the same samples, Eq. 4.93 applied to s_k, mm/s.
    percent : ndarray, shape (N - 2,)
        100 (feed - commanded) / reference_feed.
    acceleration : ndarray, shape (N - 4,)
        d^2 s_hat / dt^2 at k = 2..N-3 (Eq. 4.94), mm/s^2.
    jerk : ndarray, shape (N - 6,)
        d^3 s_hat / dt^3 at k = 3..N-4 (Eq. 4.94), mm/s^3.
    reference_feed : float
        The feed the percentages are relative to, mm/s.
    """

    Ts: float
    feed: np.ndarray
    commanded: np.ndarray
    percent: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    reference_feed: float

    @property
    def max_percent(self) -> float:
        """max_k |fluctuation|, % (Table 4.1 'Max')."""
        return float(np.max(np.abs(self.percent)))

    @property
    def mean_percent(self) -> float:
        """mean_k |fluctuation|, % (Table 4.1 'Average')."""
        return float(np.mean(np.abs(self.percent)))

    @property
    def rms_percent(self) -> float:
        return float(np.sqrt(np.mean(self.percent ** 2)))

    @property
    def worst_sample(self) -> int:
        """Sample index k (into the original sequence) of the largest |fluctuation|."""
        return int(np.argmax(np.abs(self.percent))) + 1

    def summary(self) -> dict:
        return {
            "reference_feed_mm_s": self.reference_feed,
            "max_percent": self.max_percent,
            "mean_percent": self.mean_percent,
            "rms_percent": self.rms_percent,
            "worst_sample": self.worst_sample,
            "max_feed_mm_s": float(self.feed.max()),
            "max_abs_acceleration_mm_s2": float(np.abs(self.acceleration).max()) if self.acceleration.size else 0.0,
            "max_abs_jerk_mm_s3": float(np.abs(self.jerk).max()) if self.jerk.size else 0.0,
            "samples": int(self.feed.size + 2),
        }


def feed_fluctuation(positions, s, Ts: float, reference_feed: float | None = None, *,
                     reference_positions=None) -> FeedFluctuation:
    """Feed fluctuation of reference positions against the commanded displacement (Eq. 4.93-4.94).

    Parameters
    ----------
    positions : array_like, shape (N, d)
        Tool reference positions x_k, mm (d = 2 for the X-Y table as in Eq. 4.93; any d >= 1).
    s : array_like, shape (N,)
        Commanded displacement s_k the positions were interpolated from, mm.
    Ts : float
        Sampling period, s (> 0).
    reference_feed : float, optional
        Feed the percentages refer to (> 0); default: the largest commanded feed.
    reference_positions : array_like, shape (N, d), optional
        Positions of the exact interpolation of the same s_k; when given, the commanded feed is
        their Eq. 4.93 estimate instead of the central difference of s_k.
    """
    x = np.asarray(positions, dtype=float)
    s = np.asarray(s, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise InputError(f"positions must have shape (N, d), got {x.shape}")
    if s.shape != (x.shape[0],):
        raise InputError(f"s must have shape ({x.shape[0]},) (one displacement per position), got {s.shape}")
    if x.shape[0] < 3:
        raise InputError(f"central differences need at least 3 samples, got {x.shape[0]}")
    if not (isinstance(Ts, (int, float)) and np.isfinite(Ts) and Ts > 0):
        raise InputError(f"Ts must be finite and > 0 s, got {Ts!r}")
    for name, values in (("positions", x), ("s", s)):
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            raise InputError(f"{name} has a non-finite entry at index {tuple(int(v) for v in bad[0])}")
    feed = np.linalg.norm(central_difference(x, Ts), axis=1)                  # Eq. 4.93-4.94
    if reference_positions is None:
        commanded = central_difference(s, Ts)
    else:
        ref = np.asarray(reference_positions, dtype=float)
        ref = ref[:, None] if ref.ndim == 1 else ref
        if ref.shape != x.shape:
            raise InputError(f"reference_positions must have the shape of positions {x.shape}, got {ref.shape}")
        if not np.all(np.isfinite(ref)):
            raise InputError("reference_positions has a non-finite entry")
        commanded = np.linalg.norm(central_difference(ref, Ts), axis=1)
    if reference_feed is None:
        reference_feed = float(np.max(np.abs(commanded)))
        if not reference_feed > 0:
            raise InputError("the commanded displacement does not move; pass reference_feed")
    elif not (np.isfinite(reference_feed) and reference_feed > 0):
        raise InputError(f"reference_feed must be finite and > 0 mm/s, got {reference_feed!r}")
    acceleration = central_difference(feed, Ts)                               # Eq. 4.94
    jerk = central_difference(acceleration, Ts) if acceleration.size >= 3 else np.empty(0)
    percent = 100.0 * (feed - np.abs(commanded)) / reference_feed
    return FeedFluctuation(Ts=float(Ts), feed=feed, commanded=commanded, percent=percent,
                           acceleration=acceleration, jerk=jerk, reference_feed=float(reference_feed))
