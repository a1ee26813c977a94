"""Adaptive sliding-mode controller with disturbance observer (Eq. 5.33-5.39).

Plant J_e x'' + B_e x' = u - d (Eq. 5.33, normalized: J_e = m, B_e = c). Sliding surface
S = lambda (x_r - x) + (x_r' - x') (Eq. 5.34); the Lyapunov function of Eq. 5.37 gives

    u(k)   = J_e [lambda (x_r'(k) - x'(k)) + x_r''(k)] + B_e x'(k) + d^(k) + K_s S(k)   (Eq. 5.39)
    d^(k)  = d^(k-1) + rho kappa S(k) Ts                                             (Eq. 5.35)

with kappa = 0 when d^ sits at a bound and S pushes it outwards (Eq. 5.36 prints the upper
branch as "d^ <= d^+ and S >= 0"; the projection it describes is d^ >= d^+, used here). The
error dynamics are J_e S' = -K_s S + (d - d^), d^' = rho S: S decays at K_s/J_e and the observer
converges with the slow root of J_e s^2 + K_s s + rho.

The J_e x_r'' and B_e x' terms are the model feedforward of the law; ``feedforward`` selects
them: 'velocity_acceleration' (default, Eq. 5.39 as printed), 'acceleration', 'velocity', 'none'.
x' is the measurement's velocity (the plant's backward-difference estimate).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.control.base import AxisController
from nurbs_cnc.core.control.feedforward import check_mode
from nurbs_cnc.core.control.lead_lag import _param
from nurbs_cnc.core.errors import InputError

__all__ = ["SlidingMode"]


class SlidingMode(AxisController):
    """Eq. 5.39 per sample.

    ``m`` J_e [V s^2/unit], ``c`` B_e [V s/unit], ``lam`` lambda [1/s], ``ks`` K_s [V s/unit],
    ``rho`` adaptation gain [V/unit], ``d_min``/``d_max`` observer bounds d^-/d^+ [V].
    """

    kind = "sliding_mode"

    def __init__(self, m: float, c: float, lam: float, ks: float, rho: float, d_min: float, d_max: float,
                 sample_time: float, *, feedforward: str = "velocity_acceleration", anti_windup: bool = True,
                 effort_limit: float = 10.0):
        super().__init__(sample_time, effort_limit=effort_limit, anti_windup=anti_windup)
        self.m = _param(m, "J_e (m) [V s^2/unit]", self.kind)
        self.c = _param(c, "B_e (c) [V s/unit]", self.kind, positive=False)
        self.lam = _param(lam, "lambda [1/s]", self.kind)
        self.ks = _param(ks, "K_s [V s/unit]", self.kind)
        self.rho = _param(rho, "rho [V/unit]", self.kind, positive=False)
        self.d_min, self.d_max = float(d_min), float(d_max)
        if not (np.isfinite(self.d_min) and np.isfinite(self.d_max) and self.d_min < self.d_max):
            raise InputError(f"{self.kind}: disturbance bounds need d_min < d_max (finite) [V], "
                             f"got d_min={d_min!r}, d_max={d_max!r}")
        self.model_terms = check_mode(feedforward)
        self._ma = self.m if self.model_terms in ("acceleration", "velocity_acceleration") else 0.0
        self._cv = self.c if self.model_terms in ("velocity", "velocity_acceleration") else 0.0
        self.reset()

    @property
    def feedforward_mode(self) -> str:
        return self.model_terms

    def reset(self) -> None:
        super().reset()
        self._d = 0.0
        self.surface = 0.0

    @property
    def disturbance_estimate(self) -> float:
        """d^ [V], the observer's estimate of the disturbance in effort units."""
        return self._d

    def step(self, reference, measurement) -> float:
        x_r, v_r, a_r = reference
        x, v = measurement
        ev = v_r - v
        s = self.lam * (x_r - x) + ev                                   # Eq. 5.34
        d_prev = self._d
        if (d_prev <= self.d_min and s <= 0.0) or (d_prev >= self.d_max and s >= 0.0):
            d = d_prev                                                  # kappa = 0, Eq. 5.36
        else:
            d = d_prev + self.rho * s * self.sample_time                # Eq. 5.35
        base = self.m * self.lam * ev + self._ma * a_r + self._cv * v + self.ks * s
        u = base + d                                                    # Eq. 5.39
        lim = self.effort_limit
        if self.anti_windup and ((u > lim and d > d_prev) or (u < -lim and d < d_prev)):
            d = d_prev
            u = base + d
        self._d = d
        self.surface = s
        return self._clip(u)

    def feedback_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """Linearization with kappa = 1 and x' = (x_k - x_{k-1})/Ts:
        C_y = K_s lambda + rho + K_2 (1 - z^-1) + rho Ts lambda/(1 - z^-1),
        K_2 = (J_e lambda + K_s - B_e')/Ts, B_e' the velocity term in use."""
        ts = self.sample_time
        k0 = self.ks * self.lam + self.rho
        k2 = (self.m * self.lam + self.ks - self._cv) / ts
        ki = self.rho * ts * self.lam
        # times z^2 (z - 1)/(z - 1): k0 (z^2 - z) + k2 (z - 1)^2 + ki z^2 over z^2 - z
        num = k0 * np.array([1.0, -1.0, 0.0]) + k2 * np.array([1.0, -2.0, 1.0]) + ki * np.array([1.0, 0.0, 0.0])
        return num, np.array([1.0, -1.0, 0.0])

    def reference_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """Path from the reference position alone (velocity/acceleration held at zero):
        u = (K_s lambda + rho Ts lambda/(1 - z^-1)) x_r."""
        ts = self.sample_time
        k0 = self.ks * self.lam
        ki = self.rho * ts * self.lam
        # over the same denominator z^2 - z as C_y
        return k0 * np.array([1.0, -1.0, 0.0]) + ki * np.array([1.0, 0.0, 0.0]), np.array([1.0, -1.0, 0.0])
