"""Loop-shaping controller (Eq. 5.17, discrete form Eq. 5.18).

    C(s) = K_c (s/(w_c/alpha) + 1)/(s/(alpha w_c) + 1) * (1 + K_i/s)

The lead is centred on the crossover w_c: zero at w_c/alpha, pole at alpha w_c, so it adds its
maximum phase asin((alpha^2 - 1)/(alpha^2 + 1)) and a gain of alpha exactly at w_c. It is the
lead-lag of Eq. 5.11 with alpha_ll = alpha^2 and T_c = 1/(alpha w_c); it shares that realization.
"""
from __future__ import annotations

from nurbs_cnc.core.control.lead_lag import LeadLag, _param

__all__ = ["LoopShaping"]


class LoopShaping(LeadLag):
    """Eq. 5.17 per sample. ``kc`` [V/unit] (Table 5.2's K_p), ``alpha`` [-], ``crossover``
    w_c [rad/s], ``ki`` [rad/s]; ``discretization`` 'tustin' (default) or 'euler' (Eq. 5.18)."""

    kind = "loop_shaping"

    def __init__(self, kc: float, alpha: float, crossover: float, ki: float, sample_time: float, **options):
        alpha = _param(alpha, "alpha", self.kind)
        crossover = _param(crossover, "crossover w_c [rad/s]", self.kind)
        self.alpha = alpha
        self.crossover = crossover
        super().__init__(kc, alpha * alpha, 1.0 / (alpha * crossover), ki, sample_time, **options)
