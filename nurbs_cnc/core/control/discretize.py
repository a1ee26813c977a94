"""Discrete equivalents of the controllers' first-order sections and integrators.

The thesis maps C(s) to C(z) with the backward Euler rule s = (z - 1)/(Ts z) (Eq. 5.16, 5.18).
The default here is Tustin, s = (2/Ts)(z - 1)/(z + 1): it maps the imaginary axis onto the unit
circle, so a lead keeps its phase at every frequency below Nyquist, whereas backward Euler lags
it by about w Ts/2. At Ts = 1 ms and crossovers below 100 rad/s both differ by < 3 deg; the
design helpers size the gain on the discrete loop either way, so the crossover is exact.
"""
from __future__ import annotations

from nurbs_cnc.core.errors import InputError

METHODS = ("tustin", "euler")

__all__ = ["METHODS", "check_method", "first_order", "integrator"]


def check_method(method: str) -> str:
    if method not in METHODS:
        raise InputError(f"discretization must be one of {METHODS}, got {method!r}")
    return method


def first_order(n1: float, n0: float, d1: float, d0: float, ts: float, method: str) -> tuple[float, float, float]:
    """(n1 s + n0)/(d1 s + d0) -> (b0 + b1 z^-1)/(1 + a1 z^-1); returns (b0, b1, a1)."""
    check_method(method)
    if method == "tustin":
        k = 2.0 / ts
        nb0, nb1 = n1 * k + n0, n0 - n1 * k
        da0, da1 = d1 * k + d0, d0 - d1 * k
    else:  # backward Euler: multiply through by Ts z
        nb0, nb1 = n1 + n0 * ts, -n1
        da0, da1 = d1 + d0 * ts, -d1
    if da0 == 0.0:
        raise InputError("first-order section has a pole at the sampling limit; check its time constant")
    return nb0 / da0, nb1 / da0, da1 / da0


def integrator(ts: float, method: str) -> tuple[float, float]:
    """1/s -> (g0 + g1 z^-1)/(1 - z^-1); returns (g0, g1)."""
    check_method(method)
    return (ts / 2.0, ts / 2.0) if method == "tustin" else (ts, 0.0)
