"""First- and second-order Taylor interpolation of the curve parameter (Sec. 4.2.1, Eq. 4.4-4.8).

With ds = V(k) Ts the displacement of one step,

    u(k+1) = u(k) + ds / |C'(u(k))|                                                   # Eq. 4.6
    u(k+1) = u(k) + ds / |C'| - ds^2 / 2 * (C' . C'') / |C'|^4   at u = u(k)          # Eq. 4.8

The method is sequential: every step starts from the previous u, so its error accumulates and at
s = S the parameter is short of (or past) u_m. The stepper therefore returns exactly u_m once the
commanded displacement reaches S (recording the gap it closed in ``end_gap``), and clips u to
u_m before that (counted in ``clamped_steps``): the tool never leaves the curve.
"""
from __future__ import annotations

import math

import numpy as np

from nurbs_cnc.core.errors import DomainError, InputError

__all__ = ["TaylorStepper", "taylor_increment"]


def taylor_increment(d1: np.ndarray, d2: np.ndarray | None, ds: float) -> tuple[float, bool]:
    """du of one Taylor step from the derivatives C', C'' at u(k) (d2 None: first order).

    Returns ``(du, fell_back)``: when the second-order term would reverse the step (du <= 0 for
    ds > 0, only for steps far too long for the local parameterization) the first-order du is
    used and ``fell_back`` is True, so the interpolator never runs backwards.
    """
    speed2 = float(d1 @ d1)
    if not speed2 > 0.0:
        raise DomainError("|C'(u)| = 0: the Taylor step ds / |C'(u)| is undefined at a singular point of the "
                          "parameterization")
    du1 = ds / math.sqrt(speed2)                                           # Eq. 4.6
    if d2 is None:
        return du1, False
    du2 = du1 - 0.5 * ds * ds * float(d1 @ d2) / (speed2 * speed2)         # Eq. 4.8
    if (du2 > 0.0) != (du1 > 0.0):
        return du1, True
    return du2, False


class TaylorStepper:
    """Per-step Taylor interpolator: ``u = stepper.step(s_k)`` for increasing displacements.

    Parameters
    ----------
    curve : NurbsCurve
        Tool-tip (lower) spline C(u).
    length : float
        S, total arc length, mm (from the arc-length table).
    order : 1 or 2
        Eq. 4.6 or Eq. 4.8.

    The state starts at (s = 0, u = u_0); the first call's s is the first step's end.
    """

    __slots__ = ("_curve", "_order", "_S", "_u0", "_um", "u", "s", "end_gap", "clamped_steps", "fallbacks")

    def __init__(self, curve, length: float, order: int = 1):
        if order not in (1, 2):
            raise InputError(f"Taylor order must be 1 or 2, got {order!r}")
        if not (math.isfinite(length) and length > 0):
            raise InputError(f"path length S must be finite and > 0 mm, got {length!r}")
        self._curve = curve
        self._order = order
        self._S = float(length)
        self._u0, self._um = curve.domain
        self.reset()

    def reset(self) -> None:
        self.u, self.s = self._u0, 0.0
        self.end_gap = 0.0          # u_m - u_predicted at the step that reached S
        self.clamped_steps = 0      # steps whose prediction passed u_m before s reached S
        self.fallbacks = 0          # second-order steps replaced by first-order ones

    def _increment(self, u: float, ds: float) -> float:
        D = self._curve.derivatives(u, self._order)
        du, fell_back = taylor_increment(D[1], D[2] if self._order == 2 else None, ds)
        self.fallbacks += fell_back
        return du

    def step(self, s: float) -> float:
        ds = s - self.s
        if ds == 0.0:
            return self.u
        if not math.isfinite(ds):
            raise InputError(f"displacement s = {s!r} mm is not finite")
        predicted = self.u + self._increment(self.u, ds) if self.u < self._um or ds < 0 else self._um
        if s >= self._S:
            self.end_gap = self._um - predicted
            self.u, self.s = self._um, self._S
            return self._um
        if predicted >= self._um:
            self.clamped_steps += 1
            predicted = self._um
        elif predicted < self._u0:
            predicted = self._u0
        self.u, self.s = predicted, s
        return predicted
