"""Inverse-kinematics stage: tool poses -> axis references with feedforward derivatives.

Per aligned block, IK (Eq. 4.33, 4.41-4.42) continues the previous block's solution (branch and
unwrapped C carried by ``previous``). Velocity and acceleration for the servos' feedforward are
central differences with one sample of look-ahead,

    v_k = (q_k+1 - q_k-1) / (2 Ts),      a_k = (q_k+1 - 2 q_k + q_k-1) / Ts^2,

with the ends held (q_-1 = q_0: the machine rests before t = 0; q_N = q_N-1: the settle tail).
So the points of block b go out once the first pose of block b + 1 is known; the last block
flushes all.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.kinematics.base import KinematicModel

__all__ = ["AxisReferenceChunk", "AxisReferenceStage"]


@dataclass(frozen=True)
class AxisReferenceChunk:
    """Axis references of samples k0..k0+n-1: position, velocity, acceleration (n, n_axes) in
    the machine's axis order [mm or rad, /s, /s^2]. ``last``: this chunk ends the run."""

    k0: int
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    last: bool

    @property
    def n(self) -> int:
        return int(self.position.shape[0])


class AxisReferenceStage:
    """Stateful IK over consecutive blocks of one run.

    Parameters
    ----------
    kinematics : KinematicModel of the machine
    sample_time : Ts [s]
    n_samples : N, samples in the run (the block holding N-1 flushes)
    branch : 'auto' | 'positive' | 'negative' (see nurbs_cnc.core.kinematics.rotary)
    check_strokes : raise LimitError (axis, sample) on a stroke violation
    """

    def __init__(self, kinematics: KinematicModel, sample_time: float, n_samples: int, *, branch: str = "auto",
                 check_strokes: bool = True):
        if n_samples < 1:
            raise InputError(f"a run needs at least one sample, got n_samples = {n_samples}")
        self.kinematics = kinematics
        self.axis_names = kinematics.axis_names
        self.sample_time = float(sample_time)
        self.n_samples = int(n_samples)
        self.branch = branch
        self.check_strokes = bool(check_strokes)
        self.reset()

    def reset(self) -> None:
        self._next_pose = 0          # k of the next pose expected
        self._carry = None           # q rows [k_emit - 1, k_emit] not yet emitted as centre
        self._previous = None        # last IK row: continuity of branch and C
        self.done = False

    def extend(self, n_samples: int) -> None:
        """The run now has ``n_samples`` samples (a feed hold lengthened or ended an open run)."""
        if self.done:
            raise InputError("this run's axis references are already complete")
        if n_samples < self._next_pose:
            raise InputError(f"n_samples = {n_samples} is below the {self._next_pose} poses already received")
        self.n_samples = int(n_samples)

    @property
    def next_pose(self) -> int:
        return self._next_pose

    def push(self, k0: int, positions, axes) -> AxisReferenceChunk | None:
        """Poses of samples k0..k0+n-1 (tool tips (n, 3) [mm], unit axes (n, 3)), pushed in
        order; returns the axis references that became complete (None if none did)."""
        if self.done:
            raise InputError("this run's axis references are complete; reset() before another run")
        if k0 != self._next_pose:
            raise InputError(f"poses must arrive in order: expected sample {self._next_pose}, got {k0}")
        C = np.asarray(positions, dtype=float)
        O = np.asarray(axes, dtype=float)
        n = C.shape[0]
        if n == 0 or k0 + n > self.n_samples:
            raise InputError(f"pose block {k0}..{k0 + n - 1} is empty or beyond the run's {self.n_samples} samples")
        ik = self.kinematics.inverse(C, O, branch=self.branch, previous=self._previous, path=True,
                                     check_strokes=self.check_strokes)
        q = ik.Q
        self._previous = q[-1].copy()
        self._next_pose = k0 + n
        last = self._next_pose == self.n_samples
        if self._carry is None:
            full = np.vstack([q[:1], q])                  # q_-1 = q_0
            first = 0
        else:
            full = np.vstack([self._carry, q])
            first = k0 - 1
        if last:
            full = np.vstack([full, full[-1:]])           # q_N = q_N-1
        self._carry = full[-2:] if not last else None
        centre = full[1:-1]
        if centre.shape[0] == 0:
            return None
        ts = self.sample_time
        velocity = (full[2:] - full[:-2]) / (2.0 * ts)
        acceleration = (full[2:] - 2.0 * centre + full[:-2]) / (ts * ts)
        self.done = last
        return AxisReferenceChunk(first, centre.copy(), velocity, acceleration, last)
