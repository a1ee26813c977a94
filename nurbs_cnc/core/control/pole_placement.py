"""Pole-placement (RST) controller and its design (Eq. 5.19-5.32).

The plant is written z^-d B(z^-1)/A(z^-1) (Eq. 5.19); the control law is

    R(z^-1) u(k) = T(z^-1) x_r(k) - S(z^-1) x(k)                     (Fig. 5.9, Eq. 5.20)

and the closed loop is T z^-d B / (A R + z^-d B S) (Eq. 5.21). The design solves the
Diophantine equation A R + z^-d B S = A_m A_o for R (monic) and S, with A_m the desired second-
order poles mapped by z = e^{s Ts} (Eq. 5.25-5.26) and T normalized for unit DC gain (Eq. 5.32).

Two ways to treat the ZOH zero of B (at z ~ -1 for these drives):
* ``cancel_zeros=True`` is the thesis' route (Eq. 5.22-5.23): R = B^+ R', so the zero becomes a
  hidden closed-loop mode at z ~ -1 that makes u ring at the Nyquist frequency;
* ``cancel_zeros=False`` (default) keeps the zero, as is usual for a poorly damped zero, and adds
  one observer pole A_o = 1 - a_o z^-1 (the extra equation the degree count of Eq. 5.31 needs).

With feedforward the loop acts on the error, R u = S (x_r - x) + R u_ff: with an exact inverse
plant the error then stays zero, while the poles A R + z^-d B S are unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.control.base import AxisController
from nurbs_cnc.core.control.plant import DriveDynamics
from nurbs_cnc.core.errors import InputError

__all__ = ["PolePlacement", "RSTDesign", "design_rst", "desired_poles"]


def _coefficients(values, name: str, *, monic: bool = False) -> tuple[float, ...]:
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.ndim != 1 or array.size == 0 or not np.all(np.isfinite(array)):
        raise InputError(f"pole_placement: {name} must be a non-empty vector of finite coefficients "
                         f"(powers z^0, z^-1, ...), got {values!r}")
    if monic and array[0] != 1.0:
        raise InputError(f"pole_placement: {name} must be monic (first coefficient 1), got {array[0]!r}")
    return tuple(float(v) for v in array)


def _descending(num: tuple[float, ...], den: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """N(z^-1)/D(z^-1) -> the same ratio in descending powers of z."""
    n = max(len(num), len(den))
    return (np.pad(np.asarray(num), (0, n - len(num))), np.pad(np.asarray(den), (0, n - len(den))))


class PolePlacement(AxisController):
    """RST law per sample. ``r`` (monic), ``s``, ``t``: coefficients of R, S, T in powers
    z^0, z^-1, ... (S [V/unit], T [V/unit]).

    ``error_feedback`` None (default) means True when a feedforward is present: R u = S e.
    With anti-windup the R recursion runs on the effort actually applied.
    """

    kind = "pole_placement"

    def __init__(self, r, s, t, sample_time: float, *, error_feedback: bool | None = None, **options):
        super().__init__(sample_time, **options)
        self.r = _coefficients(r, "R", monic=True)
        self.s = _coefficients(s, "S")
        self.t = _coefficients(t, "T")
        if error_feedback is None:
            error_feedback = self.feedforward_mode != "none"
        self.error_feedback = bool(error_feedback)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self._u = [0.0] * (len(self.r) - 1)   # u_fb(k-1), u_fb(k-2), ...
        self._y = [0.0] * (len(self.s) - 1)   # S input at k-1, ...
        self._x = [0.0] * (len(self.t) - 1)   # T input at k-1, ...
        self._primed = False

    def _prime(self, r: float, y: float) -> None:
        # Start from rest at the first sample: the histories hold the first sample's values and
        # the effort that keeps a resting axis still (0), so there is no start-up kick.
        sy = (r - y) if self.error_feedback else y
        self._y = [sy] * len(self._y)
        self._x = [r] * len(self._x)
        self._primed = True

    def step(self, reference, measurement) -> float:
        x_r, rv, ra = reference
        y = measurement[0]
        if not self._primed:
            self._prime(x_r, y)
        s, t, rr = self.s, self.t, self.r
        sy = (x_r - y) if self.error_feedback else y
        acc = -s[0] * sy
        for i, past in enumerate(self._y, start=1):
            acc -= s[i] * past
        if self.error_feedback:
            acc = -acc
        else:
            acc += t[0] * x_r
            for i, past in enumerate(self._x, start=1):
                acc += t[i] * past
        for i, past in enumerate(self._u, start=1):
            acc -= rr[i] * past
        u_ff = self._ff(rv, ra)
        u = self._clip(acc + u_ff)
        applied = (u - u_ff) if self.anti_windup else acc
        if self._u:
            self._u = [applied] + self._u[:-1]
        if self._y:
            self._y = [sy] + self._y[:-1]
        if self._x:
            self._x = [x_r] + self._x[:-1]
        return u

    def feedback_tf(self) -> tuple[np.ndarray, np.ndarray]:
        return _descending(self.s, self.r)

    def reference_tf(self) -> tuple[np.ndarray, np.ndarray]:
        return _descending(self.s if self.error_feedback else self.t, self.r)


@dataclass(frozen=True)
class RSTDesign:
    """R, S, T (powers z^0, z^-1, ...) and the closed-loop poles they place (complex, (n,))."""

    r: tuple[float, ...]
    s: tuple[float, ...]
    t: tuple[float, ...]
    poles: np.ndarray
    natural_frequency: float
    damping: float
    cancel_zeros: bool


def desired_poles(natural_frequency: float, damping: float, sample_time: float) -> np.ndarray:
    """Roots of s^2 + 2 zeta w s + w^2 mapped by z = e^{s Ts} (Eq. 5.25-5.26), (2,) complex."""
    w, zeta = float(natural_frequency), float(damping)
    if not (math.isfinite(w) and w > 0.0):
        raise InputError("pole_placement: natural frequency must be finite and > 0 [rad/s], "
                         f"got {natural_frequency!r}")
    if not (math.isfinite(zeta) and zeta > 0.0):
        raise InputError(f"pole_placement: damping ratio must be finite and > 0, got {damping!r}")
    s = np.roots([1.0, 2.0 * zeta * w, w * w]).astype(complex)
    return np.exp(s * sample_time)


def _solve_diophantine(a: np.ndarray, b: np.ndarray, target: np.ndarray, deg_r: int, deg_s: int):
    """A R + B S = target for monic R (deg_r) and S (deg_s), all in powers of z^-1."""
    rows = max(len(a) + deg_r, len(b) + deg_s, len(target))
    m = np.zeros((rows, deg_r + deg_s + 1))
    for j in range(deg_r):              # r_{j+1} multiplies A shifted by j+1
        m[j + 1:j + 1 + len(a), j] = a
    for j in range(deg_s + 1):          # s_j multiplies B shifted by j
        m[j:j + len(b), deg_r + j] = b
    rhs = np.zeros(rows)
    rhs[:len(target)] = target
    rhs[:len(a)] -= a                   # the monic r_0 = 1 term
    x, *_ = np.linalg.lstsq(m, rhs, rcond=None)
    residual = np.max(np.abs(m @ x - rhs))
    if residual > 1e-9 * max(1.0, np.max(np.abs(rhs))):
        raise InputError(f"pole_placement: the Diophantine equation has no exact solution "
                         f"(residual {residual:.3g}); A and B share a factor")
    return np.concatenate(([1.0], x[:deg_r])), x[deg_r:]


def design_rst(dynamics: DriveDynamics, sample_time: float, natural_frequency: float, damping: float, *,
               cancel_zeros: bool = False, observer_frequency: float | None = None) -> RSTDesign:
    """Pole placement for the ZOH drive (Eq. 5.19-5.32).

    ``natural_frequency`` w_m [rad/s] and ``damping`` zeta_m of A_m; ``observer_frequency``
    [rad/s] places the extra pole at z = e^{-w_o Ts} when the zero is kept (default 2 w_m).
    """
    num, den = dynamics.transfer_function(sample_time)
    a = den                                   # 1 + a1 z^-1 + a2 z^-2
    b = np.concatenate(([0.0], num))          # b1 z^-1 + b2 z^-2 (d = 0: the ZOH delay is in B)
    zm = desired_poles(natural_frequency, damping, sample_time)
    am = np.real(np.poly(zm))
    if cancel_zeros:
        zero = -num[1] / num[0]
        if abs(zero) >= 1.0:
            raise InputError(f"pole_placement: the plant zero at z = {zero:.6g} is not inside the unit "
                             "circle and cannot be cancelled; use cancel_zeros=false")
        b_minus = np.array([0.0, num[0]])
        _, s = _solve_diophantine(a, b_minus, am, 0, 1)
        r = np.array([1.0, -zero])            # R = B^+ (Eq. 5.22)
        t = np.array([am.sum() / b_minus.sum()])   # Eq. 5.32
        poles = np.concatenate((zm, [zero]))
    else:
        wo = 2.0 * natural_frequency if observer_frequency is None else float(observer_frequency)
        if not (math.isfinite(wo) and wo > 0.0):
            raise InputError("pole_placement: observer frequency must be finite and > 0 [rad/s], "
                             f"got {observer_frequency!r}")
        zo = math.exp(-wo * sample_time)
        ao = np.array([1.0, -zo])
        r, s = _solve_diophantine(a, b, np.polymul(am, ao), 1, 1)
        t = (am.sum() / b.sum()) * ao         # T = t0 A_o: unit DC gain, A_o cancels in x/x_r
        poles = np.concatenate((zm, [zo]))
    return RSTDesign(tuple(map(float, r)), tuple(map(float, s)), tuple(map(float, t)), poles,
                     float(natural_frequency), float(damping), bool(cancel_zeros))
