"""The multi-segment feed correction polynomial u(s) (thesis Sec. 4.2.2, Eq. 4.10, 4.19-4.21).

Segment j maps the displacement range [s^j_0, s^j_N] onto the curve parameter through a
7th-order polynomial in the normalized displacement sigma = (s - s^j_0) / (s^j_N - s^j_0):

    u_hat = a_0 sigma^7 + a_1 sigma^6 + ... + a_6 sigma + a_7                     # Eq. 4.10

Coefficients are kept as the thesis writes them, highest power first (theta^j of Eq. 4.19).
The segments are contiguous: segment j ends where segment j + 1 starts, so the table is the
n + 1 break displacements plus an (n, 8) coefficient array.

Two evaluators give bit-identical u for the same s:

* :meth:`FeedCorrectionPolynomial.__call__` / :meth:`evaluate` - vectorized over a whole
  displacement profile (searchsorted on the break table + Horner over arrays);
* :class:`FcpStepper` - the interpolator node's per-tick call: plain-float Horner with a
  segment pointer that only moves forward (or back) across neighbouring breaks, O(1) per step.

Both return exactly u_0 at s <= s_0 and exactly u_m at s >= S, and clip u into [u_0, u_m], so
the tool ends on the curve's end point and never leaves the domain.
"""
from __future__ import annotations

import math

import numpy as np

from nurbs_cnc.core.errors import DomainError, InputError

__all__ = ["ORDER", "FeedCorrectionPolynomial", "FcpStepper"]

ORDER = 7                       # Eq. 4.10: a 7th-order polynomial per segment
N_COEFFICIENTS = ORDER + 1
DOCUMENT_FORMAT = "nurbs_cnc.feed_correction"
DOCUMENT_VERSION = 1
# A displacement this far (relative to S) outside [s_0, S] is rounding and is clipped.
DOMAIN_SLACK = 1e-9
# Sorted inputs with at least this many points per segment are evaluated slice by slice.
SLICE_MIN_PER_SEGMENT = 64


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class FeedCorrectionPolynomial:
    """u(s) as n contiguous 7th-order segments (Eq. 4.19-4.21).

    Parameters
    ----------
    s_breaks : array_like, shape (n + 1,)
        Segment end points s^1_0 < s^1_N = s^2_0 < ... < s^n_N, mm (strictly increasing).
    coefficients : array_like, shape (n, 8)
        theta^j = [a_0 .. a_7] per segment, highest power of sigma first (Eq. 4.10).
    u_breaks : array_like, shape (n + 1,), optional
        Curve parameter at the breaks (the table values the fit was constrained to). Defaults to
        the polynomials' own values; ``u_breaks[0]`` and ``u_breaks[-1]`` are the exact u_0, u_m
        returned at the ends.
    eps_mse : float, optional
        Tolerance of Eq. 4.17 the segments were fitted to (informative).
    mse : array_like, shape (n,), optional
        Achieved mean square error of every segment, [u]^2 (informative).
    """

    __slots__ = ("_s", "_theta", "_u", "_eps_mse", "_mse", "_lo", "_inv", "_columns", "_inner")

    def __init__(self, s_breaks, coefficients, *, u_breaks=None, eps_mse: float | None = None, mse=None):
        try:
            s = np.array(s_breaks, dtype=float)
            theta = np.array(coefficients, dtype=float)
        except (TypeError, ValueError) as error:
            raise InputError(f"feed correction breaks and coefficients must be numbers: {error}") from None
        if s.ndim != 1 or s.size < 2:
            raise InputError(f"s_breaks must be 1-D with n + 1 >= 2 entries, got shape {s.shape}")
        n = s.size - 1
        if theta.shape != (n, N_COEFFICIENTS):
            raise InputError(
                f"coefficients must have shape ({n}, {N_COEFFICIENTS}) for {n + 1} breaks "
                f"(a_0..a_7 per segment), got {theta.shape}")
        if not np.all(np.isfinite(s)):
            raise InputError(f"s_breaks[{int(np.argmax(~np.isfinite(s)))}] is not finite")
        bad = np.argwhere(~np.isfinite(theta))
        if bad.size:
            raise InputError(f"coefficients[{bad[0][0]}, {bad[0][1]}] is not finite")
        steps = np.diff(s)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            raise InputError(f"s_breaks must increase strictly: s_breaks[{i + 1}] = {float(s[i + 1])!r} <= "
                             f"s_breaks[{i}] = {float(s[i])!r} mm")
        if u_breaks is None:
            u = np.concatenate((theta[:, -1], [theta[-1].sum()]))
        else:
            u = np.array(u_breaks, dtype=float)
            if u.shape != s.shape:
                raise InputError(f"u_breaks must have shape {s.shape} (one per break), got {u.shape}")
            if not np.all(np.isfinite(u)) or np.any(np.diff(u) <= 0):
                raise InputError("u_breaks must be finite and strictly increasing")
        if mse is not None:
            mse = np.array(mse, dtype=float)
            if mse.shape != (n,):
                raise InputError(f"mse must have shape ({n},) (one per segment), got {mse.shape}")
        self._s = _readonly(s)
        self._theta = _readonly(theta)
        self._u = _readonly(u)
        self._eps_mse = None if eps_mse is None else float(eps_mse)
        self._mse = None if mse is None else _readonly(mse)
        self._lo = _readonly(s[:-1])
        # sigma = (s - s_0^j) * (1 / (s_N^j - s_0^j)); both evaluators use this same product.
        self._inv = _readonly(1.0 / steps)
        self._columns = tuple(_readonly(theta[:, k]) for k in range(N_COEFFICIENTS))
        self._inner = _readonly(s[1:-1])

    # -- description -------------------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        return self._theta.shape[0]

    @property
    def s_breaks(self) -> np.ndarray:
        """Segment end points, mm, shape (n + 1,), read-only."""
        return self._s

    @property
    def u_breaks(self) -> np.ndarray:
        """Curve parameter at the segment end points, shape (n + 1,), read-only."""
        return self._u

    @property
    def coefficients(self) -> np.ndarray:
        """theta, shape (n, 8): a_0 (sigma^7) .. a_7 (constant) per segment, read-only."""
        return self._theta

    @property
    def length(self) -> float:
        """S, the displacement at the end of the last segment, mm."""
        return float(self._s[-1])

    @property
    def domain(self) -> tuple[float, float]:
        """(u_0, u_m)."""
        return float(self._u[0]), float(self._u[-1])

    @property
    def eps_mse(self) -> float | None:
        return self._eps_mse

    @property
    def mse(self) -> np.ndarray | None:
        """Achieved MSE (Eq. 4.17) per segment, or None when unknown."""
        return self._mse

    def __repr__(self) -> str:
        return (f"FeedCorrectionPolynomial(segments={self.n_segments}, s=[{self._s[0]:.6g}, {self._s[-1]:.6g}] mm, "
                f"u=[{self._u[0]:.6g}, {self._u[-1]:.6g}], eps_mse={self._eps_mse!r})")

    # -- evaluation --------------------------------------------------------------------------
    def _displacements(self, s) -> np.ndarray:
        try:
            x = np.asarray(s, dtype=float)
        except (TypeError, ValueError) as error:
            raise InputError(f"s must be numbers: {error}") from None
        flat = x.reshape(-1)
        lo, hi = float(self._s[0]), float(self._s[-1])
        slack = DOMAIN_SLACK * max(hi - lo, abs(hi))
        bad = ~((flat >= lo - slack) & (flat <= hi + slack))   # NaN fails both comparisons
        if bad.any():
            i = int(np.argmax(bad))
            where = f"s[{i}]" if x.ndim else "s"
            if math.isnan(flat[i]):
                raise InputError(f"{where} is NaN")
            raise DomainError(f"{where} = {float(flat[i])!r} mm is outside the feed correction range "
                              f"[{lo!r}, {hi!r}] mm")
        return x

    def segment_index(self, s) -> np.ndarray:
        """Index j of the segment that evaluates s: the first j with s <= s^j_N (Eq. 4.21)."""
        x = self._displacements(s)
        return np.searchsorted(self._inner, x, side="left")

    def __call__(self, s, nu: int = 0):
        """u_hat(s) (nu = 0), u_s (1) or u_ss (2); shape of ``s`` (a float for a scalar)."""
        if nu not in (0, 1, 2):
            raise InputError(f"nu must be 0, 1 or 2, got {nu!r}")
        if nu == 0:
            x = self._displacements(s)
            out = self._values(np.atleast_1d(x).reshape(-1)).reshape(x.shape)
            return float(out) if out.ndim == 0 else out
        return self.evaluate(s, nu)[nu]

    def _values(self, s: np.ndarray) -> np.ndarray:
        # Horner over arrays (Eq. 4.21). A long sorted profile is cut into one slice per segment and
        # evaluated with that segment's coefficients as scalars; anything else gathers the
        # coefficients per point. Both do the stepper's operations in the stepper's order.
        if s.size >= SLICE_MIN_PER_SEGMENT * self.n_segments and not np.any(s[1:] < s[:-1]):
            u = self._values_sorted(s)
        else:
            j = np.searchsorted(self._inner, s, side="left")
            sigma = s - self._lo[j]
            sigma *= self._inv[j]
            c = self._columns
            u = c[0][j]
            for k in range(1, N_COEFFICIENTS):
                u *= sigma
                u += c[k][j]
        u0, um = self._u[0], self._u[-1]
        np.clip(u, u0, um, out=u)
        u[s <= self._s[0]] = u0
        u[s >= self._s[-1]] = um
        return u

    def _values_sorted(self, s: np.ndarray) -> np.ndarray:
        u = np.empty_like(s)
        cuts = np.concatenate(([0], np.searchsorted(s, self._inner, side="right"), [s.size]))
        for j in np.flatnonzero(np.diff(cuts)):
            a, b = cuts[j], cuts[j + 1]
            sigma = s[a:b] - float(self._lo[j])
            sigma *= float(self._inv[j])
            theta = self._theta[j].tolist()
            out = u[a:b]
            np.multiply(sigma, theta[0], out=out)
            for k in range(1, N_COEFFICIENTS - 1):
                out += theta[k]
                out *= sigma
            out += theta[-1]
        return u

    def evaluate(self, s, order: int = 2) -> np.ndarray:
        """u_hat, u_s, u_ss (Eq. 4.10) up to ``order`` <= 2; shape (order + 1, *s.shape).

        u_s [1/mm] and u_ss [1/mm^2] are the polynomials' own derivatives in s; at a break the
        segment that owns it (the left one) is used - the fit makes both sides agree (C2 joints).
        """
        if order not in (0, 1, 2):
            raise InputError(f"order must be 0, 1 or 2, got {order!r}")
        x = self._displacements(s)
        flat = np.atleast_1d(x).reshape(-1)
        out = np.empty((order + 1, flat.size))
        out[0] = self._values(flat)
        if order:
            j = np.searchsorted(self._inner, flat, side="left")
            sigma = np.clip((flat - self._lo[j]) * self._inv[j], 0.0, 1.0)
            theta = self._theta[j]
            powers = np.arange(ORDER, -1, -1)                      # 7 .. 0
            for nu in range(1, order + 1):
                # d^nu/dsigma^nu of a_k sigma^(7-k), then d sigma/ds = 1 / (s_N - s_0) per order.
                factor = np.ones(N_COEFFICIENTS)
                for m in range(nu):
                    factor *= np.maximum(powers - m, 0)
                d = theta * factor
                value = np.zeros(flat.size)
                for k in range(N_COEFFICIENTS - nu):
                    value = value * sigma + d[:, k]
                out[nu] = value * self._inv[j] ** nu
        return out.reshape((order + 1,) + x.shape)

    def stepper(self) -> "FcpStepper":
        """A fresh per-step evaluator (segment pointer at the first segment)."""
        return FcpStepper(self)

    # -- persistence -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The ``feed_correction`` section of the toolpath document (floats round-trip exactly)."""
        out = {
            "format": DOCUMENT_FORMAT,
            "version": DOCUMENT_VERSION,
            "order": ORDER,
            "coefficient_order": "a_0..a_7: highest power of sigma first (thesis Eq. 4.10)",
            "eps_mse": self._eps_mse,
            "s": [float(v) for v in self._s],
            "u": [float(v) for v in self._u],
            "coefficients": [[float(v) for v in row] for row in self._theta],
        }
        if self._mse is not None:
            out["mse"] = [float(v) for v in self._mse]
        return out

    @classmethod
    def from_dict(cls, data: dict, where: str = "feed_correction") -> "FeedCorrectionPolynomial":
        """Inverse of :meth:`to_dict`; every problem names the offending key."""
        if not isinstance(data, dict):
            raise InputError(f"{where} must be an object, got {type(data).__name__}")
        if data.get("format", DOCUMENT_FORMAT) != DOCUMENT_FORMAT:
            raise InputError(f"{where}.format must be {DOCUMENT_FORMAT!r}, got {data.get('format')!r}")
        version = data.get("version", DOCUMENT_VERSION)
        if version != DOCUMENT_VERSION:
            raise InputError(f"{where}.version {version!r} is not supported (this build reads {DOCUMENT_VERSION})")
        if data.get("order", ORDER) != ORDER:
            raise InputError(f"{where}.order must be {ORDER}, got {data.get('order')!r}")
        for key in ("s", "coefficients"):
            if key not in data:
                raise InputError(f"{where} lacks {key!r}")
        eps = data.get("eps_mse")
        if eps is not None and (isinstance(eps, bool) or not isinstance(eps, (int, float)) or not eps > 0):
            raise InputError(f"{where}.eps_mse must be a number > 0 or null, got {eps!r}")
        try:
            return cls(data["s"], data["coefficients"], u_breaks=data.get("u"), eps_mse=eps, mse=data.get("mse"))
        except InputError as error:
            raise InputError(f"{where}: {error}") from None


class FcpStepper:
    """O(1)-per-step u(s) for a 1 kHz interpolator: ``u = stepper.step(s_k)``.

    Plain floats only (no numpy per call): the segment pointer moves across neighbouring breaks
    (forward as the tool advances, back after a reversal), then one 7-step Horner. Returns the
    same float as the vectorized evaluator for the same s.
    """

    __slots__ = ("_hi", "_lo", "_inv", "_theta", "_j", "_last", "_s0", "_S", "_u0", "_um", "_lo_slack", "_hi_slack")

    def __init__(self, fcp: FeedCorrectionPolynomial):
        self._hi = tuple(float(v) for v in fcp.s_breaks[1:])
        self._lo = tuple(float(v) for v in fcp.s_breaks[:-1])
        self._inv = tuple(float(v) for v in fcp._inv)
        self._theta = tuple(tuple(float(v) for v in row) for row in fcp.coefficients)
        self._last = fcp.n_segments - 1
        self._j = 0
        self._s0, self._S = float(fcp.s_breaks[0]), float(fcp.s_breaks[-1])
        self._u0, self._um = fcp.domain
        slack = DOMAIN_SLACK * max(self._S - self._s0, abs(self._S))
        self._lo_slack, self._hi_slack = self._s0 - slack, self._S + slack

    @property
    def segment(self) -> int:
        """Index of the segment the last step used."""
        return self._j

    def reset(self) -> None:
        self._j = 0

    def step(self, s: float) -> float:
        """u_hat(s) for one displacement s [mm] (Eq. 4.20-4.21)."""
        if not (self._lo_slack <= s <= self._hi_slack):
            if s != s:
                raise InputError("s is NaN")
            raise DomainError(f"s = {s!r} mm is outside the feed correction range [{self._s0!r}, {self._S!r}] mm")
        if s >= self._S:
            self._j = self._last
            return self._um
        if s <= self._s0:
            self._j = 0
            return self._u0
        j = self._j
        hi = self._hi
        while s > hi[j]:
            j += 1
        while j and s <= hi[j - 1]:
            j -= 1
        self._j = j
        x = (s - self._lo[j]) * self._inv[j]
        a0, a1, a2, a3, a4, a5, a6, a7 = self._theta[j]
        u = ((((((a0 * x + a1) * x + a2) * x + a3) * x + a4) * x + a5) * x + a6) * x + a7
        if u > self._um:
            return self._um
        if u < self._u0:
            return self._u0
        return u
