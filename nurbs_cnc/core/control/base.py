"""What every axis controller shares: the reference sample, the DAC limit, the feedforward, and
the linear view (C_r, C_y) that the analysis and design helpers work on.

A controller answers one sample with ``u = step(reference, measurement)``:
``reference`` is (position, velocity, acceleration) of the axis command at t_k, ``measurement``
is (position, velocity) of the encoder at t_k (:class:`~.plant.Measurement`); ``u`` [V] is
already limited to +-effort_limit. Linear controllers are u = C_r(z) r - C_y(z) y + u_ff; the
error-feedback ones have C_r = C_y.
"""
from __future__ import annotations

import math
from typing import ClassVar, NamedTuple

import numpy as np

from nurbs_cnc.core.control.feedforward import InversePlantFeedforward, check_mode
from nurbs_cnc.core.errors import InputError

__all__ = ["AxisController", "Reference"]


class Reference(NamedTuple):
    """Axis command at one sample: position [unit], velocity [unit/s], acceleration [unit/s^2]."""

    position: float
    velocity: float = 0.0
    acceleration: float = 0.0


class AxisController:
    """Base of the per-axis controllers.

    Parameters
    ----------
    sample_time : float
        Ts [s]; must equal the plant's (checked where they meet).
    effort_limit : float
        DAC range +-effort_limit [V]; the output is clipped and the integrators stop winding.
    feedforward : InversePlantFeedforward or None
    anti_windup : bool
        Conditional integration: an integrator increment that would push a saturated output
        further into saturation is dropped.
    """

    kind: ClassVar[str] = "controller"

    def __init__(self, sample_time: float, *, effort_limit: float = 10.0,
                 feedforward: InversePlantFeedforward | None = None, anti_windup: bool = True):
        ts = float(sample_time)
        if not (math.isfinite(ts) and ts > 0.0):
            raise InputError(f"{self.kind}: sample time must be finite and > 0 [s], got {sample_time!r}")
        lim = float(effort_limit)
        if not (math.isfinite(lim) and lim > 0.0):
            raise InputError(f"{self.kind}: effort limit must be finite and > 0 [V], got {effort_limit!r}")
        if feedforward is not None and abs(feedforward.sample_time - ts) > 1e-12 * ts:
            raise InputError(f"{self.kind}: feedforward sample time {feedforward.sample_time} s "
                             f"differs from the controller's {ts} s")
        self.sample_time = ts
        self.effort_limit = lim
        self.feedforward = feedforward
        self.anti_windup = bool(anti_windup)
        self.saturated = False

    @property
    def feedforward_mode(self) -> str:
        return "none" if self.feedforward is None else check_mode(self.feedforward.mode)

    def _ff(self, velocity: float, acceleration: float) -> float:
        return 0.0 if self.feedforward is None else self.feedforward.step(velocity, acceleration)

    def _clip(self, u: float) -> float:
        lim = self.effort_limit
        if u > lim:
            self.saturated = True
            return lim
        if u < -lim:
            self.saturated = True
            return -lim
        self.saturated = False
        return u

    def reset(self) -> None:
        """Clear every internal state (filters, integrators, histories, feedforward)."""
        self.saturated = False
        if self.feedforward is not None:
            self.feedforward.reset()

    def step(self, reference, measurement) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- linear view ---------------------------------------------------------------------------
    def feedback_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """C_y(z) as (num, den) in descending powers of z: u = -C_y y (unsaturated, no ff)."""
        raise NotImplementedError

    def reference_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """C_r(z): the path from the reference position to u (equal to C_y for error feedback)."""
        return self.feedback_tf()
