"""One interface for every real-time interpolation method (thesis Sec. 4.2, Fig. 4.1).

    interpolator = Interpolator(toolpath, arc_table, "fcp", fcp=fcp)   # DoubleSpline or NurbsCurve
    # of a toolpath document: nurbs_cnc.pipeline.program.interpolator_of(document, "fcp")
    result = interpolator.interpolate(s)          # s(k), mm; or feed=V(k), Ts=...
    result.u, result.position, result.orientation, result.status

and, for the 1 kHz interpolator node, the same u(k) one tick at a time:

    stepper = interpolator.stepper()
    u = stepper.step(s_k)

Methods: ``natural`` (Eq. 4.3), ``taylor1`` (Eq. 4.6), ``taylor2`` (Eq. 4.8), ``taylor-knots``
(Taylor with the knot-span check of Lei et al., Sec. 4.2.1) and ``fcp`` (the feed correction
polynomial, Eq. 4.9-4.21). Every method returns exactly u_m where s reaches S and never leaves
[u_0, u_m]; natural and fcp are strictly increasing in s (no stall) by construction, the Taylor
methods advance on every step with ds > 0 until they reach u_m.

The tool pose is the lower (tool-tip) spline C(u) and, for a 5-axis double spline, the unit tool
axis O(u) = (C_up(u) - C(u)) / |C_up(u) - C(u)| (Sec. 3.3, Eq. 3.30).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry.double_spline import DoubleSpline
from nurbs_cnc.core.geometry.nurbs import NurbsCurve
from nurbs_cnc.core.geometry.arclength_inverse import arc_length_inverse
from nurbs_cnc.core.interpolation.fcp import FeedCorrectionPolynomial
from nurbs_cnc.core.interpolation.fcp_fit import fit_feed_correction
from nurbs_cnc.core.interpolation.fluctuation import FeedFluctuation, feed_fluctuation
from nurbs_cnc.core.interpolation.natural import NaturalInterpolation
from nurbs_cnc.core.interpolation.taylor import TaylorStepper
from nurbs_cnc.core.interpolation.taylor_knots import KnotSpanTaylorStepper

__all__ = ["METHODS", "InterpolationStatus", "InterpolationResult", "Interpolator", "displacement_from_feed"]

METHODS = ("natural", "taylor1", "taylor2", "taylor-knots", "fcp")
# s beyond S by less than this (relative) is rounding of the feed profile and is clipped.
LENGTH_SLACK = 1e-9
# |u_m - prediction| at s = S below this (relative to the domain) counts as landing on u_m.
END_TOLERANCE = 1e-12


class InterpolationStatus(str, Enum):
    """How the run ended."""

    OK = "ok"                          # reached s = S on u_m (or stopped where s stops) with no correction
    END_CORRECTED = "end_corrected"    # a Taylor prediction missed u_m at s = S; the last step closed end_gap
    CLAMPED = "clamped"                # a Taylor prediction passed u_m before s = S; u held at u_m
    INCOMPLETE = "incomplete"          # the displacement sequence stops before S (the tool stops short)


def displacement_from_feed(feed, Ts: float) -> np.ndarray:
    """s(0) = 0, s(k + 1) = s(k) + V(k) Ts (Eq. 4.2): shape (K + 1,) for K feeds [mm/s]."""
    if not (isinstance(Ts, (int, float)) and math.isfinite(Ts) and Ts > 0):
        raise InputError(f"Ts must be finite and > 0 s, got {Ts!r}")
    V = np.asarray(feed, dtype=float)
    if V.ndim != 1 or V.size < 1:
        raise InputError(f"feed must be a 1-D sequence V(k) of >= 1 values, got shape {V.shape}")
    bad = np.flatnonzero(~np.isfinite(V) | (V < 0))
    if bad.size:
        raise InputError(f"feed V[{bad[0]}] = {float(V[bad[0]])!r} mm/s must be finite and >= 0")
    return np.concatenate(([0.0], np.cumsum(V * Ts)))


@dataclass(frozen=True)
class InterpolationResult:
    """u(k) and the tool pose for a displacement sequence s(k).

    Attributes
    ----------
    method : str
    status : InterpolationStatus
    s : ndarray, shape (K,)            commanded displacement, mm
    u : ndarray, shape (K,)            curve parameter
    position : ndarray, shape (K, d) or None   tool tip C(u), mm
    orientation : ndarray, shape (K, 3) or None   unit tool axis O(u)
    end_gap : float                    u_m - (the method's prediction at s = S); 0 for natural / fcp
    clamped_steps : int                Taylor steps whose prediction passed u_m before s = S
    fallbacks : int                    second-order Taylor steps replaced by first-order ones
    compute_time : float               wall time of the u(k) computation, s
    """

    method: str
    status: InterpolationStatus
    s: np.ndarray
    u: np.ndarray
    position: np.ndarray | None
    orientation: np.ndarray | None
    end_gap: float = 0.0
    clamped_steps: int = 0
    fallbacks: int = 0
    compute_time: float = 0.0
    details: dict = field(default_factory=dict)

    @property
    def time_per_sample(self) -> float:
        """compute_time / K, s."""
        return self.compute_time / max(1, self.u.size)

    def fluctuation(self, Ts: float, reference_feed: float | None = None, reference_positions=None) -> FeedFluctuation:
        """Eq. 4.93-4.94 statistics of the tool-tip positions against s(k) (or against the positions
        of the exact interpolation, see :func:`~.fluctuation.feed_fluctuation`)."""
        if self.position is None:
            raise InputError("this result was computed without the pose; call interpolate(..., pose=True)")
        return feed_fluctuation(self.position, self.s, Ts, reference_feed, reference_positions=reference_positions)

    def summary(self) -> dict:
        return {
            "method": self.method,
            "status": self.status.value,
            "samples": int(self.u.size),
            "end_gap_u": self.end_gap,
            "clamped_steps": self.clamped_steps,
            "fallbacks": self.fallbacks,
            "compute_time_s": self.compute_time,
            "time_per_sample_s": self.time_per_sample,
            **self.details,
        }


class Interpolator:
    """Curve parameter and tool pose from a displacement (or feed) sequence, by one method.

    Parameters
    ----------
    toolpath : DoubleSpline or NurbsCurve
        The double spline (tool tip + tool-axis top, Sec. 3.3) or just the tool-tip curve C(u), mm.
    arc_table : ArcLengthTable
        The tool tip's arc-length table (Sec. 3.5): S for every method, the knot-span lengths for
        ``taylor-knots``, the (u_i, s_i) data for fitting the feed correction polynomial.
    method : str
        One of METHODS.
    fcp : FeedCorrectionPolynomial, optional
        Pre-fitted segments (the toolpath document's ``feed_correction``); for ``fcp``.
    eps_mse : float, optional
        Fit the feed correction polynomial here with this tolerance when ``fcp`` is not given.
    taylor_order : 1 or 2
        Order of the steps of ``taylor-knots``.
    """

    def __init__(self, toolpath, arc_table, method: str = "fcp", *, fcp: FeedCorrectionPolynomial | None = None,
                 eps_mse: float | None = None, taylor_order: int = 2):
        if method not in METHODS:
            raise InputError(f"interpolation method must be one of {METHODS}, got {method!r}")
        if isinstance(toolpath, NurbsCurve):
            toolpath = DoubleSpline(toolpath)
        if not isinstance(toolpath, DoubleSpline):
            raise InputError(f"toolpath must be a DoubleSpline or NurbsCurve, got {type(toolpath).__name__}")
        if arc_table is None or getattr(arc_table, "s", None) is None:
            raise InputError("the toolpath has no arc-length table (u_i, s_i); compute it with "
                             "geometry.arc_length(curve, eps) or load a toolpath document that carries one")
        curve = toolpath.tool_tip
        self.toolpath = toolpath
        self.curve = curve
        self.arc_table = arc_table
        self.method = method
        self.length = float(arc_table.length)
        self.domain = curve.domain
        u_tab = np.asarray(arc_table.u)
        if abs(u_tab[0] - self.domain[0]) > 1e-12 * max(1.0, abs(self.domain[0])) or \
                abs(u_tab[-1] - self.domain[1]) > 1e-12 * max(1.0, abs(self.domain[1])):
            raise InputError(f"the arc-length table covers u = [{float(u_tab[0])!r}, {float(u_tab[-1])!r}], not "
                             f"the curve domain {self.domain!r}: it belongs to another curve")
        if taylor_order not in (1, 2):
            raise InputError(f"taylor_order must be 1 or 2, got {taylor_order!r}")
        self.taylor_order = taylor_order
        self.fcp = None
        if method == "fcp":
            if fcp is None:
                if eps_mse is None:
                    raise InputError("method 'fcp' needs the feed correction segments: pass fcp= (the toolpath "
                                     "document's feed_correction) or eps_mse= to fit them")
                fcp = fit_feed_correction(curve, arc_table, eps_mse)
            if not isinstance(fcp, FeedCorrectionPolynomial):
                raise InputError(f"fcp must be a FeedCorrectionPolynomial, got {type(fcp).__name__}")
            if abs(fcp.length - self.length) > 1e-9 * self.length or fcp.s_breaks[0] != 0.0:
                raise InputError(f"the feed correction polynomial covers s = [{float(fcp.s_breaks[0])!r}, "
                                 f"{fcp.length!r}] mm but the path runs over [0, {self.length!r}] mm: it was "
                                 f"fitted to another table")
            if any(abs(a - b) > 1e-12 * max(1.0, abs(b)) for a, b in zip(fcp.domain, self.domain)):
                raise InputError(f"the feed correction polynomial maps onto u = {fcp.domain!r}, not the curve "
                                 f"domain {self.domain!r}")
            self.fcp = fcp
        self._natural = NaturalInterpolation(self.domain, self.length)
        self.stepper()  # validates the method's own inputs (e.g. the knot-span table) up front

    # -- per step -----------------------------------------------------------------------------
    def stepper(self):
        """A fresh per-step evaluator with ``step(s) -> u`` and ``reset()``; same u(k) as interpolate()."""
        if self.method == "natural":
            return self._natural.stepper()
        if self.method == "fcp":
            return self.fcp.stepper()
        if self.method == "taylor-knots":
            return KnotSpanTaylorStepper(self.curve, self.arc_table, self.taylor_order)
        return TaylorStepper(self.curve, self.length, 1 if self.method == "taylor1" else 2)

    # -- whole sequences ----------------------------------------------------------------------
    def _check_displacements(self, s) -> np.ndarray:
        try:
            s = np.array(s, dtype=float)
        except (TypeError, ValueError) as error:
            raise InputError(f"s must be a 1-D sequence of displacements in mm: {error}") from None
        if s.ndim != 1 or s.size < 1:
            raise InputError(f"s must be a 1-D sequence of >= 1 displacements, got shape {s.shape}")
        bad = np.flatnonzero(~np.isfinite(s))
        if bad.size:
            raise InputError(f"s[{bad[0]}] = {float(s[bad[0]])!r} is not finite")
        back = np.flatnonzero(np.diff(s) < 0)
        if back.size:
            k = int(back[0]) + 1
            raise InputError(f"s must be non-decreasing (the tool moves forward or holds): s[{k}] = {float(s[k])!r} < "
                             f"s[{k - 1}] = {float(s[k - 1])!r} mm")
        if s[0] < 0:
            raise DomainError(f"s[0] = {float(s[0])!r} mm is before the start of the path (s >= 0)")
        slack = LENGTH_SLACK * self.length
        if s[-1] > self.length + slack:
            k = int(np.argmax(s > self.length + slack))
            raise DomainError(f"s[{k}] = {float(s[k])!r} mm is past the end of the path, S = {self.length!r} mm")
        return np.minimum(s, self.length)

    def parameters(self, s) -> np.ndarray:
        """u(k) for a displacement sequence (checked); vectorized for natural and fcp."""
        return self._run(self._check_displacements(s))[0]

    def _run(self, s: np.ndarray):
        started = time.perf_counter()
        extra = {}
        if self.method == "natural":
            u = self._natural.parameters(s)
        elif self.method == "fcp":
            u = self.fcp(s)
            extra = {"segments": self.fcp.n_segments}
        else:
            stepper = self.stepper()
            step = stepper.step
            u = np.fromiter((step(x) for x in s.tolist()), dtype=float, count=s.size)
            extra = {"end_gap": stepper.end_gap, "clamped_steps": stepper.clamped_steps,
                     "fallbacks": stepper.fallbacks}
            if self.method == "taylor-knots":
                extra["details"] = {"knot_crossings": stepper.crossings, "span_solves": stepper.solves}
        return u, time.perf_counter() - started, extra

    def interpolate(self, s=None, *, feed=None, Ts: float | None = None, pose: bool = True) -> InterpolationResult:
        """Interpolate a displacement sequence s(k) [mm], or a feed sequence V(k) [mm/s] with Ts [s].

        Raises InputError / DomainError for a sequence that is not finite, decreases, starts
        before 0 or passes S (beyond rounding).
        """
        if (s is None) == (feed is None):
            raise InputError("give either the displacement sequence s or the feed sequence feed (with Ts)")
        if feed is not None:
            if Ts is None:
                raise InputError("a feed sequence needs the sampling period Ts")
            s = displacement_from_feed(feed, Ts)
        s = self._check_displacements(s)
        u, elapsed, extra = self._run(s)
        details = extra.pop("details", {})
        if "segments" in extra:
            details["segments"] = extra.pop("segments")
        end_gap = float(extra.get("end_gap", 0.0))
        clamped = int(extra.get("clamped_steps", 0))
        if s[-1] < self.length:
            status = InterpolationStatus.INCOMPLETE
        elif clamped:
            status = InterpolationStatus.CLAMPED
        elif abs(end_gap) > END_TOLERANCE * (self.domain[1] - self.domain[0]):
            status = InterpolationStatus.END_CORRECTED
        else:
            status = InterpolationStatus.OK
        position, orientation = self.pose(u) if pose else (None, None)
        return InterpolationResult(method=self.method, status=status, s=s, u=u, position=position,
                                   orientation=orientation, end_gap=end_gap, clamped_steps=clamped,
                                   fallbacks=int(extra.get("fallbacks", 0)), compute_time=elapsed, details=details)

    def exact_positions(self, s) -> np.ndarray:
        """C(u(s)) with the exact arc-length inverse (:func:`~nurbs_cnc.core.geometry.arc_length_inverse`): the reference a
        perfect interpolator would command; offline only."""
        return self.curve(arc_length_inverse(self.curve, self.arc_table, self._check_displacements(s)))

    def pose(self, u):
        """(C(u), O(u) or None): tool tip [mm] and unit tool axis; vectorized over u."""
        position = self.curve(u)
        if not self.toolpath.has_orientation:
            return position, None
        # O = TA / |TA| with TA = C_up - C (Eq. 3.30); the tip is already evaluated.
        axis = self.toolpath.tool_axis_top(u) - position
        norm = np.linalg.norm(axis, axis=-1, keepdims=True)
        if not np.all(norm > 0.0):
            k = int(np.argmin(norm.reshape(-1)))
            raise DomainError(f"the tool axis is degenerate at sample {k}: tool tip and tool_axis_top coincide")
        return position, axis / norm
