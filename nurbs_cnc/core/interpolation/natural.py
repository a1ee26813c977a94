"""Natural interpolation: the curve parameter advances in proportion to the displacement (Eq. 4.3).

Eq. 4.3 increments u by (u_m - u_0) / S * ds(k) each step; summed from s(0) = 0 this is the closed
form u(k) = u_0 + (u_m - u_0) s(k) / S, which both evaluators use so that rounding does not
accumulate and s = S lands exactly on u_m. It is exact only for an arc-length parameterized curve;
on a NURBS its error is the whole nonlinearity of u(s) (Fig. 4.15).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["NaturalInterpolation", "NaturalStepper"]


class NaturalInterpolation:
    """u(s) = u_0 + (u_m - u_0) s / S on s in [0, S] (Eq. 4.3).

    Parameters
    ----------
    domain : (u_0, u_m) of the curve.
    length : S, the total arc length, mm (> 0).
    """

    __slots__ = ("u0", "um", "length", "_rate")

    def __init__(self, domain: tuple[float, float], length: float):
        u0, um = float(domain[0]), float(domain[1])
        if not (np.isfinite(u0) and np.isfinite(um) and u0 < um):
            raise InputError(f"curve domain must be finite with u_0 < u_m, got {domain!r}")
        if not (np.isfinite(length) and length > 0):
            raise InputError(f"path length S must be finite and > 0 mm, got {length!r}")
        self.u0, self.um, self.length = u0, um, float(length)
        self._rate = (um - u0) / self.length

    def parameters(self, s: np.ndarray) -> np.ndarray:
        """u for displacements s (1-D, mm, already checked to lie in [0, S])."""
        u = self.u0 + self._rate * np.asarray(s, dtype=float)
        np.clip(u, self.u0, self.um, out=u)
        u[s >= self.length] = self.um
        return u

    def stepper(self) -> "NaturalStepper":
        return NaturalStepper(self)


class NaturalStepper:
    """Per-step form of :class:`NaturalInterpolation`: ``u = stepper.step(s)``."""

    __slots__ = ("_u0", "_um", "_S", "_rate")

    def __init__(self, natural: NaturalInterpolation):
        self._u0, self._um, self._S, self._rate = natural.u0, natural.um, natural.length, natural._rate

    def reset(self) -> None:
        """Stateless; kept for the common stepper interface."""

    def step(self, s: float) -> float:
        if s >= self._S:
            return self._um
        u = self._u0 + self._rate * s
        if u < self._u0:
            return self._u0
        return self._um if u > self._um else u
