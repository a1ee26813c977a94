"""Controller design helpers: from the plant and a target to controller parameters.

* Loop shaping / lead-lag (Eq. 5.12-5.18): for a crossover w_c and phase margin PM, K_i = w_c/10
  (Sec. 5.3.2), alpha is the smallest lead that gives PM at w_c and K_c puts |L| = 1 at w_c. The
  thesis does this on the continuous loop (Eq. 5.14-5.15); here it is solved on the discrete
  loop (ZOH plant x discretized controller), so the running loop has exactly w_c and PM.
* From a closed-loop bandwidth target instead of w_c: the crossover is searched until the -3 dB
  bandwidth of position/reference equals the target.
* Pole placement: w_n and zeta (Eq. 5.25-5.32), or zeta and a bandwidth target.
Each helper returns a design object with the parameters, the loop analysis, and ``controller()``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from nurbs_cnc.core.checks import positive_number
from nurbs_cnc.core.control.analysis import (LoopAnalysis, bandwidth, check_stability, closed_loop_tf,
                                             frequency_response, loop_tf)
from nurbs_cnc.core.control.lead_lag import LeadLag
from nurbs_cnc.core.control.loop_shaping import LoopShaping
from nurbs_cnc.core.control.plant import DriveDynamics
from nurbs_cnc.core.control.pole_placement import PolePlacement, RSTDesign, design_rst
from nurbs_cnc.core.errors import InputError

__all__ = ["LeadLagDesign", "LoopShapingDesign", "PolePlacementDesign", "design_lead_lag",
           "design_loop_shaping", "design_pole_placement", "drive_gain_from_loop_shaping"]

ALPHA_MAX = 1.0e3
# The lead is sized for this much more than the requested margin, so that the margin read back
# at a numerically located crossover (python-control, analysis.py) never falls below the request.
PM_GUARD_DEG = 1.0e-4


def _one_target(primary, bandwidth_hz, what: str, name: str) -> None:
    if (primary is None) == (bandwidth_hz is None):
        raise InputError(f"{what} design needs exactly one of {name} or bandwidth_hz, "
                         f"got {'both' if primary is not None else 'neither'}")


@dataclass(frozen=True)
class LoopShapingDesign:
    """Eq. 5.17 parameters (kc [V/unit], alpha, crossover [rad/s], ki [rad/s]) and the analysis."""

    kc: float
    alpha: float
    crossover: float
    ki: float
    sample_time: float
    discretization: str
    analysis: LoopAnalysis

    def controller(self, **options) -> LoopShaping:
        return LoopShaping(self.kc, self.alpha, self.crossover, self.ki, self.sample_time,
                           discretization=self.discretization, **options)


@dataclass(frozen=True)
class LeadLagDesign:
    """Eq. 5.11 parameters (kc [V/unit], alpha, tc [s], ki [rad/s]) and the analysis."""

    kc: float
    alpha: float
    tc: float
    ki: float
    sample_time: float
    discretization: str
    analysis: LoopAnalysis

    @property
    def lead_phase_deg(self) -> float:
        """phi of Eq. 5.13, asin((alpha - 1)/(alpha + 1))."""
        return math.degrees(math.asin((self.alpha - 1.0) / (self.alpha + 1.0)))

    def controller(self, **options) -> LeadLag:
        return LeadLag(self.kc, self.alpha, self.tc, self.ki, self.sample_time,
                       discretization=self.discretization, **options)


@dataclass(frozen=True)
class PolePlacementDesign:
    rst: RSTDesign
    sample_time: float
    analysis: LoopAnalysis

    def controller(self, **options) -> PolePlacement:
        return PolePlacement(self.rst.r, self.rst.s, self.rst.t, self.sample_time, **options)


# -- loop shaping --------------------------------------------------------------------------------
def _unit_gain_loop(g_wc: complex, ts, alpha, wc, ki, method):
    """(|L|, phase margin [deg]) at w_c for K_c = 1; ``g_wc`` is the plant's G(e^{j w_c Ts})."""
    cn, cd = LoopShaping(1.0, alpha, wc, ki, ts, discretization=method).feedback_tf()
    h = complex(frequency_response(cn, cd, wc, ts)) * g_wc
    pm = 180.0 + math.degrees(math.atan2(h.imag, h.real))
    return abs(h), (pm - 360.0 if pm > 180.0 else pm)


def _loop_shaping_at(dynamics, ts, wc, pm_target, ki_ratio, alpha, method):
    ki = ki_ratio * wc
    gn, gd = dynamics.transfer_function(ts)
    g_wc = complex(frequency_response(gn, gd, wc, ts))
    if alpha is None:
        def shortfall(a):
            return _unit_gain_loop(g_wc, ts, a, wc, ki, method)[1] - pm_target - PM_GUARD_DEG

        if shortfall(1.0) >= 0.0:
            alpha = 1.0
        else:
            if shortfall(ALPHA_MAX) < 0.0:
                best = _unit_gain_loop(g_wc, ts, ALPHA_MAX, wc, ki, method)[1]
                raise InputError(f"loop_shaping: a phase margin of {pm_target} deg is out of reach at "
                                 f"crossover {wc:.4g} rad/s (at most {best:.2f} deg with alpha = {ALPHA_MAX:g}); "
                                 "lower the crossover or the phase margin")
            alpha = brentq(shortfall, 1.0, ALPHA_MAX, xtol=1e-13, rtol=1e-15)
            while shortfall(alpha) < 0.0:   # land on the side that meets the margin
                alpha = math.nextafter(alpha, math.inf)
    mag, _ = _unit_gain_loop(g_wc, ts, alpha, wc, ki, method)
    return 1.0 / mag, float(alpha), ki


def design_loop_shaping(dynamics: DriveDynamics, sample_time: float, *, crossover: float | None = None,
                        bandwidth_hz: float | None = None, phase_margin_deg: float = 60.0,
                        ki_ratio: float = 0.1, alpha: float | None = None,
                        discretization: str = "tustin") -> LoopShapingDesign:
    """Loop-shaping design (Eq. 5.17-5.18) on the discrete loop.

    Give ``crossover`` w_c [rad/s] or ``bandwidth_hz`` (closed-loop -3 dB). ``alpha`` fixes the
    lead (then only K_c is sized and the margin is whatever results); ``ki_ratio`` = K_i/w_c.
    """
    _one_target(crossover, bandwidth_hz, "loop_shaping", "crossover")
    ts = positive_number(sample_time, "sample time [s]")
    pm = float(phase_margin_deg)
    if not 0.0 < pm < 90.0:
        raise InputError(f"loop_shaping: phase margin must be in (0, 90) deg, got {phase_margin_deg!r}")
    ki_ratio = float(ki_ratio)
    if not (math.isfinite(ki_ratio) and ki_ratio >= 0.0):
        raise InputError(f"loop_shaping: ki_ratio must be finite and >= 0, got {ki_ratio!r}")
    if alpha is not None:
        alpha = positive_number(alpha, "loop_shaping: alpha")

    def build(wc):
        kc, a, ki = _loop_shaping_at(dynamics, ts, wc, pm, ki_ratio, alpha, discretization)
        return LoopShaping(kc, a, wc, ki, ts, discretization=discretization)

    if crossover is not None:
        wc = positive_number(crossover, "loop_shaping: crossover [rad/s]")
    else:
        wc = _solve_for_bandwidth(lambda w: build(w), dynamics, ts,
                                  2.0 * math.pi * positive_number(bandwidth_hz, "loop_shaping: bandwidth_hz"),
                                  "loop_shaping crossover")
    ctrl = build(wc)
    result = check_stability(dynamics, ts, ctrl)
    return LoopShapingDesign(ctrl.kc, ctrl.alpha, wc, ctrl.ki, ts, discretization, result)


def design_lead_lag(dynamics: DriveDynamics, sample_time: float, *, crossover: float | None = None,
                    bandwidth_hz: float | None = None, phase_margin_deg: float = 60.0,
                    ki_ratio: float = 0.1, discretization: str = "tustin") -> LeadLagDesign:
    """Lead-lag design (Eq. 5.12-5.16): K_i = ki_ratio w_c, the lead phase phi of Eq. 5.14 and
    alpha = (1 + sin phi)/(1 - sin phi), T_c = 1/(w_c sqrt(alpha)) (Eq. 5.13), K_c of Eq. 5.15.
    With T_c centred on w_c this is the loop-shaping lead with alpha_ll = alpha_ls^2, so the
    same discrete-loop solver is used."""
    ls = design_loop_shaping(dynamics, sample_time, crossover=crossover, bandwidth_hz=bandwidth_hz,
                             phase_margin_deg=phase_margin_deg, ki_ratio=ki_ratio,
                             discretization=discretization)
    alpha = ls.alpha ** 2
    return LeadLagDesign(ls.kc, alpha, 1.0 / (ls.crossover * math.sqrt(alpha)), ls.ki, ls.sample_time,
                         discretization, ls.analysis)


# -- pole placement ------------------------------------------------------------------------------
def design_pole_placement(dynamics: DriveDynamics, sample_time: float, *, natural_frequency: float | None = None,
                          damping: float = 0.9, bandwidth_hz: float | None = None, cancel_zeros: bool = False,
                          observer_frequency: float | None = None) -> PolePlacementDesign:
    """RST pole placement (Eq. 5.19-5.32) for w_n [rad/s] and zeta, or zeta and ``bandwidth_hz``."""
    _one_target(natural_frequency, bandwidth_hz, "pole_placement", "natural_frequency")
    ts = positive_number(sample_time, "sample time [s]")

    def build(wn):
        rst = design_rst(dynamics, ts, wn, damping, cancel_zeros=cancel_zeros,
                         observer_frequency=observer_frequency)
        return PolePlacement(rst.r, rst.s, rst.t, ts), rst

    if natural_frequency is not None:
        wn = positive_number(natural_frequency, "pole_placement: natural frequency [rad/s]")
    else:
        wn = _solve_for_bandwidth(lambda w: build(w)[0], dynamics, ts,
                                  2.0 * math.pi * positive_number(bandwidth_hz, "pole_placement: bandwidth_hz"),
                                  "pole_placement natural frequency")
    ctrl, rst = build(wn)
    return PolePlacementDesign(rst, ts, check_stability(dynamics, ts, ctrl))


# -- shared search -------------------------------------------------------------------------------
def _solve_for_bandwidth(make, dynamics, ts, target, what: str) -> float:
    """The parameter w (crossover or w_n) whose loop has -3 dB bandwidth ``target`` [rad/s]."""
    nyquist = math.pi / ts
    if not target < 0.5 * nyquist:
        raise InputError(f"bandwidth {target / (2 * math.pi):.4g} Hz is too close to Nyquist "
                         f"({nyquist / (2 * math.pi):.4g} Hz) for Ts = {ts} s")

    def excess(log_w):
        n, d = closed_loop_tf(dynamics, ts, make(math.exp(log_w)))
        if np.max(np.abs(np.roots(d))) >= 1.0:
            return math.inf
        return math.log(bandwidth(n, d, ts) / target)

    lo, hi = math.log(target / 8.0), math.log(target * 1.5)
    f_lo, f_hi = excess(lo), excess(hi)
    for _ in range(20):
        if f_lo < 0.0 < f_hi:
            break
        if f_lo >= 0.0:
            lo -= math.log(2.0)
            f_lo = excess(lo)
        if f_hi <= 0.0:
            hi += math.log(1.5)
            f_hi = excess(hi)
    else:
        raise InputError(f"no {what} reaches a closed-loop bandwidth of {target / (2 * math.pi):.4g} Hz")
    return math.exp(brentq(excess, lo, hi, xtol=1e-12, rtol=1e-14))


# -- identification from a published design ------------------------------------------------------
def drive_gain_from_loop_shaping(inertia: float, damping: float, kc: float, alpha: float, crossover: float,
                                 ki: float, sample_time: float, discretization: str = "euler") -> float:
    """K_a K_t K_e of a drive J q'' + B q' = K_a K_t K_e u for which the published loop-shaping
    gains (Table 5.2) cross over exactly at ``crossover`` on the discrete loop.

    The loop is linear in 1/(K_a K_t K_e) with the shape J/B fixed, so one evaluation suffices.
    """
    shape = DriveDynamics(positive_number(inertia, "J [kg m^2]"), float(damping))
    ctrl = LoopShaping(kc, alpha, crossover, ki, sample_time, discretization=discretization)
    ln, ld = loop_tf(shape, sample_time, ctrl)
    return float(1.0 / abs(frequency_response(ln, ld, crossover, sample_time)))
