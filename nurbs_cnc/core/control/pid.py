"""PID controller (Eq. 5.7) with a filtered derivative.

    C(s) = K_p + K_i/s + K_d s/(T_f s + 1)

A pure derivative has no bounded discrete equivalent under Tustin (it would ring at Nyquist), so
the derivative is rolled off at 1/T_f; T_f -> 0 recovers Eq. 5.7.
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.control.base import AxisController
from nurbs_cnc.core.control.discretize import check_method, first_order, integrator
from nurbs_cnc.core.control.lead_lag import _param

__all__ = ["PID"]


class PID(AxisController):
    """Eq. 5.7 per sample. ``kp`` [V/unit], ``ki`` [V/(unit s)], ``kd`` [V s/unit],
    ``derivative_filter`` T_f [s] (default 5 Ts); ``discretization`` 'tustin' or 'euler'."""

    kind = "pid"

    def __init__(self, kp: float, ki: float, kd: float, sample_time: float, *,
                 derivative_filter: float | None = None, discretization: str = "tustin", **options):
        super().__init__(sample_time, **options)
        self.kp = _param(kp, "kp [V/unit]", self.kind, positive=False)
        self.ki = _param(ki, "ki [V/(unit s)]", self.kind, positive=False)
        self.kd = _param(kd, "kd [V s/unit]", self.kind, positive=False)
        tf = 5.0 * self.sample_time if derivative_filter is None else derivative_filter
        self.derivative_filter = _param(tf, "derivative_filter T_f [s]", self.kind)
        self.discretization = check_method(discretization)
        ts = self.sample_time
        self._d0, self._d1, self._da1 = first_order(1.0, 0.0, self.derivative_filter, 1.0, ts,
                                                    self.discretization)
        self._g0, self._g1 = integrator(ts, self.discretization)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self._e1 = 0.0
        self._dv1 = 0.0  # filtered derivative at k-1
        self._w = 0.0    # integral of the error [unit s]

    def step(self, reference, measurement) -> float:
        r, rv, ra = reference
        e = r - measurement[0]
        dv = self._d0 * e + self._d1 * self._e1 - self._da1 * self._dv1
        w = self._w + self._g0 * e + self._g1 * self._e1
        u_ff = self._ff(rv, ra)
        u = self.kp * e + self.ki * w + self.kd * dv + u_ff
        lim = self.effort_limit
        if self.anti_windup and (u > lim or u < -lim):
            increment = self.ki * (w - self._w)
            if (u > lim and increment > 0.0) or (u < -lim and increment < 0.0):
                w = self._w
                u = self.kp * e + self.ki * w + self.kd * dv + u_ff
        self._e1, self._dv1, self._w = e, dv, w
        return self._clip(u)

    def feedback_tf(self) -> tuple[np.ndarray, np.ndarray]:
        # Common denominator (z - 1)(z + da1).
        z1 = np.array([1.0, -1.0])
        zd = np.array([1.0, self._da1])
        p = self.kp * np.polymul(z1, zd)
        i = self.ki * np.polymul(np.array([self._g0, self._g1]), zd)
        d = self.kd * np.polymul(np.array([self._d0, self._d1]), z1)
        return np.polyadd(np.polyadd(p, i), d), np.polymul(z1, zd)
