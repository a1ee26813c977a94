"""Inverse-plant feedforward u_ff = m a_r + c v_r (the model of Eq. 4.97 / 5.33 run backwards).

A ZOH holds u_k over [t_k, t_k + Ts), so an effort computed from the reference at t_k acts on
average half a sample late. With ``zoh_compensation`` the reference is extrapolated to the
middle of the sample, v(t_k + Ts/2) = v_k + a_k Ts/2 and a(t_k + Ts/2) = a_k + (a_k - a_{k-1})/2
(jerk from the backward difference of the commanded acceleration), which makes the commanded
velocity at t_{k+1} exact to O(Ts^2) and removes most of the residual error the loop must fix.
"""
from __future__ import annotations

from nurbs_cnc.core.errors import InputError

MODES = ("none", "velocity", "acceleration", "velocity_acceleration")

__all__ = ["MODES", "InversePlantFeedforward", "check_mode"]


def check_mode(mode) -> str:
    if mode is True:
        return "velocity_acceleration"
    if mode in (False, None):
        return "none"
    if mode not in MODES:
        raise InputError(f"feedforward must be one of {MODES} (or true/false), got {mode!r}")
    return mode


class InversePlantFeedforward:
    """Per-step feedforward effort [V] from the commanded velocity and acceleration.

    Parameters: ``m`` [V s^2/unit], ``c`` [V s/unit] of the plant model, ``sample_time`` [s],
    ``mode`` in :data:`MODES`, ``zoh_compensation`` (see the module docstring).
    """

    def __init__(self, m: float, c: float, sample_time: float, mode: str = "velocity_acceleration",
                 zoh_compensation: bool = True):
        self.mode = check_mode(mode)
        self.m = float(m) if self.mode in ("acceleration", "velocity_acceleration") else 0.0
        self.c = float(c) if self.mode in ("velocity", "velocity_acceleration") else 0.0
        self.sample_time = float(sample_time)
        self.zoh_compensation = bool(zoh_compensation)
        self.reset()

    def reset(self) -> None:
        self._a_prev = None

    def step(self, velocity: float, acceleration: float) -> float:
        if self.mode == "none":
            return 0.0
        v, a = velocity, acceleration
        if self.zoh_compensation:
            a_prev = a if self._a_prev is None else self._a_prev
            self._a_prev = acceleration
            v = v + 0.5 * self.sample_time * a
            a = a + 0.5 * (a - a_prev)
        return self.m * a + self.c * v
