"""Real-time pacing of the lockstep exchange: deadlines, overruns, lateness and the margin.

Step k + 1 is due at t0 + (k + 1) Ts of the wall clock (absolute deadlines: a late step does
not move the later ones). When every axis has answered step k at wall time ``now``, the
step's *slack* is ``deadline - now`` [s]: positive, the plant waits that long before it
releases step k + 1 (the budget left of that step); negative, the step overran its deadline by
``now - deadline`` (its lateness) and is released at once.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Pacer", "PacingWindow"]


@dataclass
class PacingWindow:
    """Slack statistics of a run of steps (a report period or the whole run).

    steps: steps counted; overruns: steps answered after their deadline; worst_lateness_s: the
    largest ``now - deadline`` [s] (0 when no step was late); margin_mean_s / margin_min_s: mean
    and smallest slack [s] (the budget left per step; the smallest is negative after an overrun)."""

    steps: int = 0
    overruns: int = 0
    worst_lateness_s: float = 0.0
    margin_sum_s: float = 0.0
    margin_min_s: float = math.inf

    def add(self, slack: float) -> None:
        self.steps += 1
        self.margin_sum_s += slack
        if slack < self.margin_min_s:
            self.margin_min_s = slack
        if slack < 0.0:
            self.overruns += 1
            if -slack > self.worst_lateness_s:
                self.worst_lateness_s = -slack

    @property
    def margin_mean_s(self) -> float:
        return self.margin_sum_s / self.steps if self.steps else 0.0

    def to_dict(self, sample_time: float) -> dict:
        """The figures in s and as a fraction of the sample period (``margin`` = mean slack / Ts)."""
        low = self.margin_min_s if self.steps else 0.0
        return {"overruns": self.overruns, "worst_lateness_s": self.worst_lateness_s,
                "margin_mean_s": self.margin_mean_s, "margin_min_s": low,
                "margin": self.margin_mean_s / sample_time, "paced_steps": self.steps}


class Pacer:
    """Deadlines of a paced run: ``start(t0)``, then ``wait(k1, now)`` once step k1 - 1 is
    answered returns the seconds to wait before releasing step k1 (0 when it is late) and
    counts its slack in the run's and the current window's statistics."""

    def __init__(self, sample_time: float):
        if not sample_time > 0:
            raise ValueError(f"sample_time must be > 0 s, got {sample_time}")
        self.sample_time = float(sample_time)
        self.start(0.0)

    def start(self, t0: float) -> None:
        self.t0 = float(t0)
        self.run = PacingWindow()
        self.window = PacingWindow()

    def wait(self, k1: int, now: float) -> float:
        slack = self.t0 + k1 * self.sample_time - now
        self.run.add(slack)
        self.window.add(slack)
        return max(slack, 0.0)

    def take_window(self) -> PacingWindow:
        """The window since the last call (and a new one begins)."""
        window, self.window = self.window, PacingWindow()
        return window
