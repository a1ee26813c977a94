"""Servo stage: one axis controller answering each step of the lockstep exchange once."""
from __future__ import annotations

from nurbs_cnc.core.control.base import AxisController
from nurbs_cnc.core.errors import InputError

__all__ = ["ServoStage"]


class ServoStage:
    """``effort = answer(k, reference, measurement)`` [V] for axis ``axis``.

    ``reference`` = (position, velocity, acceleration) of the axis command at t_k,
    ``measurement`` = (encoder position, velocity estimate) at t_k. Idempotent for a repeated k:
    a re-sent joint state returns the stored answer and never steps the controller twice. Steps
    must otherwise follow one another from k = 0.
    """

    __slots__ = ("axis", "controller", "_k", "_effort")

    def __init__(self, axis: str, controller: AxisController):
        self.axis = str(axis)
        self.controller = controller
        self.reset()

    def reset(self) -> None:
        self.controller.reset()
        self._k = -1
        self._effort = 0.0

    @property
    def last_step(self) -> int:
        """The last answered k (-1 before the first)."""
        return self._k

    @property
    def last_effort(self) -> float:
        return self._effort

    def answer(self, k: int, reference, measurement) -> float:
        if k == self._k:
            return self._effort
        if k != self._k + 1:
            raise InputError(f"servo {self.axis!r}: step {k} does not follow the last answered step {self._k}")
        self._effort = float(self.controller.step(reference, measurement))
        self._k = k
        return self._effort
