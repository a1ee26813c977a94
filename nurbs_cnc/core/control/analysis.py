"""Linear analysis of one servo loop: ZOH plant G(z) with a controller u = C_r r - C_y y.

Everything is evaluated on the discrete loop (plant sampled with its ZOH, controller as
realized), so crossover, margins and bandwidth are those of the loop that actually runs.
Transfer functions are (num, den) in descending powers of z.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from nurbs_cnc.core.control.plant import DriveDynamics
from nurbs_cnc.core.errors import InputError

__all__ = ["LoopAnalysis", "UnstableDesignError", "analyze_loop", "bandwidth", "check_stability",
           "closed_loop_tf", "crossovers", "frequency_response", "loop_tf"]


class UnstableDesignError(InputError):
    """A controller that would not stabilize its plant; ``analysis`` holds the evidence."""

    def __init__(self, message: str, analysis: "LoopAnalysis | None" = None):
        super().__init__(message)
        self.analysis = analysis


def _horner(coefficients, z: complex) -> complex:
    acc = 0j
    for c in coefficients:
        acc = acc * z + c
    return acc


def frequency_response(num, den, omega, sample_time: float):
    """H(e^{j w Ts}) for w [rad/s] (any shape; a scalar w gives a Python complex)."""
    if np.ndim(omega) == 0:
        # root finders call this one frequency at a time: plain Horner beats numpy's overhead
        z = cmath.exp(1j * float(omega) * sample_time)
        return _horner(num, z) / _horner(den, z)
    z = np.exp(1j * np.asarray(omega, dtype=float) * sample_time)
    return np.polyval(num, z) / np.polyval(den, z)


def loop_tf(dynamics: DriveDynamics, sample_time: float, controller) -> tuple[np.ndarray, np.ndarray]:
    """Loop transfer L = C_y G, broken at the plant input."""
    gn, gd = dynamics.transfer_function(sample_time)
    cn, cd = controller.feedback_tf()
    return np.polymul(cn, gn), np.polymul(cd, gd)


def closed_loop_tf(dynamics: DriveDynamics, sample_time: float, controller) -> tuple[np.ndarray, np.ndarray]:
    """Reference position -> axis position, y/r = G C_r / (1 + G C_y), without feedforward."""
    gn, gd = dynamics.transfer_function(sample_time)
    yn, yd = controller.feedback_tf()
    rn, rd = controller.reference_tf()
    char = np.polyadd(np.polymul(gd, yd), np.polymul(gn, yn))
    if len(rd) == len(yd) and np.allclose(rd, yd, rtol=0.0, atol=1e-15):
        return np.polymul(gn, rn), char
    return np.polymul(np.polymul(gn, rn), yd), np.polymul(rd, char)


def _grid(sample_time: float, points: int = 4000) -> np.ndarray:
    return np.geomspace(1e-3, 0.999 * math.pi / sample_time, points)


def crossovers(num, den, sample_time: float) -> np.ndarray:
    """All gain crossover frequencies |L| = 1 [rad/s] below Nyquist, ascending."""
    def log_mag(w):
        return math.log(abs(frequency_response(num, den, w, sample_time)))

    w = _grid(sample_time)
    lm = np.log(np.abs(frequency_response(num, den, w, sample_time)))
    idx = np.nonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))[0]
    return np.array([brentq(log_mag, w[i], w[i + 1], xtol=1e-12, rtol=1e-14) for i in idx
                     if log_mag(w[i]) * log_mag(w[i + 1]) <= 0.0])


def bandwidth(num, den, sample_time: float, drop_db: float = -3.0) -> float:
    """First frequency [rad/s] where |H| falls drop_db below its DC gain; inf if it never does."""
    dc = abs(np.polyval(num, 1.0) / np.polyval(den, 1.0))
    if not math.isfinite(dc) or dc == 0.0:
        raise InputError("bandwidth needs a finite, non-zero DC gain")
    level = dc * 10.0 ** (drop_db / 20.0)

    def excess(w):
        return abs(frequency_response(num, den, w, sample_time)) - level

    w = _grid(sample_time)
    below = np.nonzero(np.abs(frequency_response(num, den, w, sample_time)) < level)[0]
    if below.size == 0:
        return math.inf
    i = below[0]
    if i == 0 or excess(w[i - 1]) * excess(w[i]) > 0.0:
        return float(w[i])
    return float(brentq(excess, w[i - 1], w[i], xtol=1e-12, rtol=1e-14))


@dataclass(frozen=True)
class LoopAnalysis:
    """Discrete-loop figures of one axis.

    ``crossover`` [rad/s] is the gain crossover with the smallest phase margin (nan if none),
    ``phase_margin`` [deg], ``gain_margin`` [-] (inf when the phase never crosses -180 deg),
    ``poles`` the closed-loop poles (complex), ``pole_radius`` their largest modulus,
    ``bandwidth`` the -3 dB bandwidth of position/reference [rad/s] (nan if not defined).
    """

    crossover: float
    phase_margin: float
    gain_margin: float
    poles: np.ndarray
    pole_radius: float
    bandwidth: float

    @property
    def stable(self) -> bool:
        return self.pole_radius < 1.0

    @property
    def bandwidth_hz(self) -> float:
        return self.bandwidth / (2.0 * math.pi)

    def summary(self) -> str:
        return (f"crossover {self.crossover:.4g} rad/s, phase margin {self.phase_margin:.3f} deg, "
                f"gain margin {self.gain_margin:.4g}, largest closed-loop pole radius {self.pole_radius:.6f}, "
                f"bandwidth {self.bandwidth_hz:.4g} Hz")


def _phase_margin(num, den, w: float, sample_time: float) -> float:
    angle = math.degrees(float(np.angle(frequency_response(num, den, w, sample_time))))
    pm = 180.0 + angle
    return pm - 360.0 if pm > 180.0 else pm


def _gain_margin(num, den, sample_time: float) -> float:
    w = _grid(sample_time)
    h = frequency_response(num, den, w, sample_time)
    im = h.imag
    idx = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (h.real[:-1] < 0.0))[0]
    margins = []

    def imag(x):
        return frequency_response(num, den, x, sample_time).imag

    for i in idx:
        if imag(w[i]) * imag(w[i + 1]) > 0.0:   # a sign flip of rounding noise, not a crossing
            continue
        wi = brentq(imag, w[i], w[i + 1], xtol=1e-12)
        margins.append(1.0 / abs(frequency_response(num, den, wi, sample_time)))
    if not margins:
        return math.inf
    return float(min(margins, key=lambda g: abs(math.log(g))))


def analyze_loop(dynamics: DriveDynamics, sample_time: float, controller) -> LoopAnalysis:
    ln, ld = loop_tf(dynamics, sample_time, controller)
    wcs = crossovers(ln, ld, sample_time)
    if wcs.size:
        pms = [_phase_margin(ln, ld, w, sample_time) for w in wcs]
        j = int(np.argmin(np.abs(pms)))
        wc, pm = float(wcs[j]), float(pms[j])
    else:
        wc, pm = math.nan, math.nan
    tn, td = closed_loop_tf(dynamics, sample_time, controller)
    poles = np.roots(td)
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    try:
        bw = bandwidth(tn, td, sample_time) if radius < 1.0 else math.nan
    except InputError:  # no finite DC gain: bandwidth undefined
        bw = math.nan
    return LoopAnalysis(wc, pm, _gain_margin(ln, ld, sample_time), poles, radius, bw)


def check_stability(dynamics: DriveDynamics, sample_time: float, controller, axis: str | None = None) -> LoopAnalysis:
    """Analyze the loop; raise :class:`UnstableDesignError` when a closed-loop pole is on or
    outside the unit circle."""
    where = "" if axis is None else f"axis {axis!r}: "
    if abs(controller.sample_time - sample_time) > 1e-12 * sample_time:
        raise InputError(f"{where}controller sample time {controller.sample_time} s differs from "
                         f"the plant's {sample_time} s")
    result = analyze_loop(dynamics, sample_time, controller)
    if not result.stable:
        worst = result.poles[int(np.argmax(np.abs(result.poles)))]
        raise UnstableDesignError(
            f"{where}{controller.kind} design is unstable: closed-loop pole at z = {worst:.6g} "
            f"has radius {result.pole_radius:.6f} >= 1 (phase margin {result.phase_margin:.2f} deg at "
            f"{result.crossover:.4g} rad/s, gain margin {result.gain_margin:.4g})", result)
    return result
