"""Lead-lag compensator with integrator (Eq. 5.11, discrete form Eq. 5.16).

    C(s) = K_c (1 + alpha T_c s)/(1 + T_c s) * (K_i + s)/s

alpha > 1 is a phase lead (zero at 1/(alpha T_c) below the pole at 1/T_c), alpha < 1 a lag.
Realized as the first-order section followed by the PI factor 1 + K_i/s, so the integrator state
is explicit and can be held when the DAC saturates.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.checks import positive_number
from nurbs_cnc.core.control.base import AxisController
from nurbs_cnc.core.control.discretize import check_method, first_order, integrator

__all__ = ["LeadLag"]


def _param(value, name: str, kind: str, *, positive: bool = True) -> float:
    """A controller parameter, named in errors as '<kind>: <name>'."""
    return positive_number(value, f"{kind}: {name}", strict=positive)


class LeadLag(AxisController):
    """Eq. 5.11 per sample. ``kc`` [V/unit], ``alpha`` [-], ``tc`` [s], ``ki`` [rad/s];
    ``discretization`` 'tustin' (default) or 'euler' (the thesis' Eq. 5.16)."""

    kind = "lead_lag"

    def __init__(self, kc: float, alpha: float, tc: float, ki: float, sample_time: float, *,
                 discretization: str = "tustin", **options):
        super().__init__(sample_time, **options)
        self.kc = _param(kc, "kc [V/unit]", self.kind)
        self.alpha_lead = _param(alpha, "alpha", self.kind)
        self.tc = _param(tc, "tc [s]", self.kind)
        self.ki = _param(ki, "ki [rad/s]", self.kind, positive=False)
        self.discretization = check_method(discretization)
        ts = self.sample_time
        self._b0, self._b1, self._a1 = first_order(self.alpha_lead * self.tc, 1.0, self.tc, 1.0, ts,
                                                   self.discretization)
        self._g0, self._g1 = integrator(ts, self.discretization)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self._e1 = 0.0  # e_{k-1}
        self._v1 = 0.0  # lead output v_{k-1}
        self._w = 0.0   # integral of v

    @property
    def integral(self) -> float:
        """State of the integrator (integral of the lead output) [unit s]."""
        return self._w

    def step(self, reference, measurement) -> float:
        r, rv, ra = reference
        y = measurement[0]
        e = r - y
        v = self._b0 * e + self._b1 * self._e1 - self._a1 * self._v1
        w = self._w + self._g0 * v + self._g1 * self._v1
        kc, ki = self.kc, self.ki
        u_ff = self._ff(rv, ra)
        u = kc * (v + ki * w) + u_ff
        lim = self.effort_limit
        if self.anti_windup and (u > lim or u < -lim):
            increment = kc * ki * (w - self._w)
            if (u > lim and increment > 0.0) or (u < -lim and increment < 0.0):
                w = self._w
                u = kc * (v + ki * w) + u_ff
        self._e1, self._v1, self._w = e, v, w
        return self._clip(u)

    def feedback_tf(self) -> tuple[np.ndarray, np.ndarray]:
        lead_num = np.array([self._b0, self._b1])
        lead_den = np.array([1.0, self._a1])
        pi_num = np.array([1.0 + self.ki * self._g0, self.ki * self._g1 - 1.0])
        pi_den = np.array([1.0, -1.0])
        return self.kc * np.polymul(lead_num, pi_num), np.polymul(lead_den, pi_den)
