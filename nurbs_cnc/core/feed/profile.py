"""The scheduled feed profile: displacement s(t) along the toolpath, evaluable at any time.

A :class:`FeedProfile` is a piecewise polynomial in time of degree <= 5 (cubic pieces for the
limited-jerk profile, quintic for the jerk-continuous one), held as a
``scipy.interpolate.PPoly``. s, f = ds/dt, a, j are its exact derivatives, vectorized over t.
Before t = 0 the tool rests at s = 0 and from t = T on it rests at s = S, so an interpolator
sampling k Ts past the end reads the end point, not an extrapolation.

Units: s in mm, t in s, f in mm/s, a in mm/s^2, j in mm/s^3.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.interpolate import PPoly

from nurbs_cnc.core.errors import DomainError, InputError

DEGREE = 5
SEGMENT_KINDS = ("accel", "cruise", "decel")


@dataclass(frozen=True)
class Segment:
    """One planned piece of motion: a transition ('accel' / 'decel') or a 'cruise' at constant feed.

    ``A``, ``J`` are the acceleration / jerk bounds the transition was sized with (0 for a cruise).
    """

    kind: str
    t0: float
    t1: float
    s0: float
    s1: float
    f0: float
    f1: float
    A: float = 0.0
    J: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, raw: dict, where: str = "segment") -> "Segment":
        if not isinstance(raw, dict):
            raise InputError(f"{where} must be an object, got {type(raw).__name__}")
        if raw.get("kind") not in SEGMENT_KINDS:
            raise InputError(f"{where}.kind must be one of {SEGMENT_KINDS}, got {raw.get('kind')!r}")
        values = {}
        for name in ("t0", "t1", "s0", "s1", "f0", "f1", "A", "J"):
            value = raw.get(name, 0.0 if name in ("A", "J") else None)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"{where}.{name} must be a finite number, got {value!r}")
            values[name] = float(value)
        return cls(kind=raw["kind"], **values)


class FeedProfile:
    """s(t) on [0, T] as pieces ``coefficients[i]`` (ascending powers of t - breaks[i]).

    Parameters
    ----------
    breaks : (M + 1,) piece start times, breaks[0] = 0, strictly increasing; T = breaks[-1].
    coefficients : (M, k <= 6) polynomial coefficients of s in local time, ascending powers.
    length : S [mm]; s(T) returns exactly this value. Defaults to the last piece's end value.
    shape : 'limited-jerk' or 'smooth' (informative: how the transitions were built).
    segments : the planner's segment table (informative; kept in the JSON document).
    """

    def __init__(self, breaks, coefficients, length: float | None = None,
                 shape: str = "limited-jerk", segments=()):
        breaks = np.asarray(breaks, dtype=float)
        coefficients = np.asarray(coefficients, dtype=float)
        if breaks.ndim != 1 or breaks.size < 2:
            raise InputError(f"breaks must be a 1-D array of >= 2 times, got shape {breaks.shape}")
        if coefficients.ndim != 2 or coefficients.shape[0] != breaks.size - 1 or not 1 <= coefficients.shape[1] <= DEGREE + 1:
            raise InputError(f"coefficients must have shape ({breaks.size - 1}, <= {DEGREE + 1}) for "
                             f"{breaks.size} breaks, got {coefficients.shape}")
        if not (np.all(np.isfinite(breaks)) and np.all(np.isfinite(coefficients))):
            raise InputError("breaks and coefficients must be finite")
        if breaks[0] != 0.0:
            raise InputError(f"breaks[0] must be 0 s, got {breaks[0]!r}")
        steps = np.diff(breaks)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            raise InputError(f"breaks must increase strictly; breaks[{i + 1}] = {breaks[i + 1]!r} <= breaks[{i}] = {breaks[i]!r}")
        padded = np.zeros((coefficients.shape[0], DEGREE + 1))
        padded[:, :coefficients.shape[1]] = coefficients
        self._breaks = breaks
        self._coefficients = padded
        self._poly = PPoly(padded[:, ::-1].T.copy(), breaks, extrapolate=False)
        end = float(self._poly(breaks[-1]))
        self._length = end if length is None else float(length)
        if not math.isfinite(self._length) or self._length <= 0.0:
            raise InputError(f"length must be finite and > 0 mm, got {self._length!r}")
        self.shape = shape
        self.segments = tuple(segments)
        # Displacement at each break: the lookup table of the inverse t(s).
        self._s_breaks = np.minimum(np.maximum.accumulate(self._poly(breaks[:-1])), self._length)

    # -- properties ---------------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Total time T [s]."""
        return float(self._breaks[-1])

    @property
    def length(self) -> float:
        """Total displacement S [mm]."""
        return self._length

    @property
    def breaks(self) -> np.ndarray:
        return self._breaks.copy()

    @property
    def coefficients(self) -> np.ndarray:
        """(M, 6) ascending-power coefficients of s in local time per piece."""
        return self._coefficients.copy()

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, t, order: int = 3) -> np.ndarray:
        """(order + 1, *t.shape): s, f, a, j, ... at the times t (any shape); order <= 5."""
        t = np.asarray(t, dtype=float)
        if not 0 <= order <= DEGREE:
            raise InputError(f"order must be in 0..{DEGREE}, got {order!r}")
        if np.isnan(t).any():
            raise InputError(f"times must not be NaN (first NaN at index {int(np.argmax(np.isnan(t.ravel())))})")
        flat = t.ravel()
        inside = (flat >= 0.0) & (flat < self.duration)
        out = np.zeros((order + 1, flat.size))
        out[0] = np.where(flat >= self.duration, self._length, 0.0)
        if inside.any():
            ti = flat[inside]
            s = self._poly(ti)
            out[0, inside] = np.clip(s, 0.0, self._length)
            for nu in range(1, order + 1):
                out[nu, inside] = self._poly(ti, nu)
        return out.reshape((order + 1,) + t.shape)

    def s(self, t):
        """Displacement [mm] at t."""
        return self.evaluate(t, 0)[0]

    def f(self, t):
        """Feed ds/dt [mm/s] at t."""
        return self.evaluate(t, 1)[1]

    def a(self, t):
        """Tangential acceleration [mm/s^2] at t."""
        return self.evaluate(t, 2)[2]

    def j(self, t):
        """Tangential jerk [mm/s^3] at t."""
        return self.evaluate(t, 3)[3]

    def __call__(self, t, nu: int = 0):
        return self.evaluate(t, nu)[nu]

    def time_at(self, s, tol: float = 1e-13):
        """Inverse t(s) [s] for displacements s in [0, S] (vectorized).

        s(t) is non-decreasing, so each value is bracketed in one piece and found by Newton steps
        safeguarded by bisection. Where the tool rests (s = 0 at the start, S at the end) the
        first time it gets there is returned.
        """
        s = np.asarray(s, dtype=float)
        flat = s.ravel()
        bad = ~np.isfinite(flat) | (flat < 0.0) | (flat > self._length * (1 + 1e-15))
        if bad.any():
            i = int(np.argmax(bad))
            raise DomainError(f"displacement s[{i}] = {flat[i]!r} mm is outside [0, {self._length!r}] mm")
        target = np.minimum(flat, self._length)
        piece = np.clip(np.searchsorted(self._s_breaks, target, side="right") - 1, 0, self._breaks.size - 2)
        lo = np.zeros_like(target)
        hi = self._breaks[piece + 1] - self._breaks[piece]
        c = self._coefficients[piece]                         # (n, 6)
        # Start from the linear interpolation inside the piece.
        s_lo = c[:, 0]
        s_hi = _horner(c, hi)
        span = np.where(s_hi > s_lo, s_hi - s_lo, 1.0)
        tau = np.clip((target - s_lo) / span, 0.0, 1.0) * hi
        for _ in range(60):
            value = _horner(c, tau) - target
            lo = np.where(value <= 0.0, tau, lo)
            hi = np.where(value > 0.0, tau, hi)
            slope = _horner(_derivative(c), tau)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = tau - value / slope
            ok = (slope > 0.0) & (newton > lo) & (newton < hi)
            new = np.where(ok, newton, 0.5 * (lo + hi))
            if np.all(np.abs(new - tau) <= tol * np.maximum(1.0, self.duration)):
                tau = new
                break
            tau = new
        tau = np.where(target <= s_lo, 0.0, tau)          # exactly at a piece start (e.g. rest at 0)
        t = self._breaks[piece] + tau
        t = np.where(flat >= self._length, self.duration, t)
        return t.reshape(s.shape)

    def sample(self, Ts: float):
        """(t, s) at t_k = k Ts, k = 0..ceil(T/Ts): the displacement sequence s(k) of the interpolator."""
        if not (isinstance(Ts, (int, float)) and math.isfinite(Ts) and Ts > 0):
            raise InputError(f"Ts must be finite and > 0 s, got {Ts!r}")
        n = int(math.ceil(self.duration / Ts - 1e-9))
        t = np.arange(n + 1) * Ts
        return t, self.s(t)

    # -- persistence --------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """A JSON-able dict; floats survive ``json`` exactly (repr round trip)."""
        return {
            "shape": self.shape,
            "duration": self.duration,
            "length": self._length,
            "breaks": [float(x) for x in self._breaks],
            "coefficients": [[float(x) for x in row] for row in self._coefficients],
            "segments": [seg.to_dict() for seg in self.segments],
        }

    @classmethod
    def from_dict(cls, raw: dict, where: str = "profile") -> "FeedProfile":
        if not isinstance(raw, dict):
            raise InputError(f"{where} must be an object, got {type(raw).__name__}")
        for key in ("breaks", "coefficients", "length"):
            if key not in raw:
                raise InputError(f"{where} lacks {key!r}")
        try:
            breaks = np.asarray(raw["breaks"], dtype=float)
            coefficients = np.asarray(raw["coefficients"], dtype=float)
        except (TypeError, ValueError) as error:
            raise InputError(f"{where}.breaks / coefficients must be arrays of numbers: {error}") from None
        segments = [Segment.from_dict(seg, f"{where}.segments[{i}]") for i, seg in enumerate(raw.get("segments", []))]
        profile = cls(breaks, coefficients, length=raw["length"], shape=str(raw.get("shape", "limited-jerk")),
                      segments=segments)
        duration = raw.get("duration")
        if duration is not None and duration != profile.duration:
            raise InputError(f"{where}.duration {duration!r} does not match the last break {profile.duration!r}")
        return profile

    def __repr__(self) -> str:
        return (f"FeedProfile(shape={self.shape!r}, duration={self.duration:.6g} s, length={self._length:.6g} mm, "
                f"pieces={self._breaks.size - 1})")


def _horner(c: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Row-wise polynomial values: c (n, k) ascending, tau (n,)."""
    out = c[:, -1].copy()
    for k in range(c.shape[1] - 2, -1, -1):
        out = out * tau + c[:, k]
    return out


def _derivative(c: np.ndarray) -> np.ndarray:
    return c[:, 1:] * np.arange(1, c.shape[1])


def profile_from_pieces(pieces, length: float, shape: str, segments=()) -> FeedProfile:
    """Chain ``(duration, coefficients)`` pieces (local time) into one FeedProfile."""
    durations = np.array([d for d, _ in pieces], dtype=float)
    breaks = np.concatenate(([0.0], np.cumsum(durations)))
    coefficients = np.array([c for _, c in pieces], dtype=float)
    return FeedProfile(breaks, coefficients, length=length, shape=shape, segments=segments)
