"""What every kinematic model shares: its machine, axis order and stroke checks."""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError, LimitError
from nurbs_cnc.core.kinematics import _validate
from nurbs_cnc.core.machine import AXIS_ORDER, Machine


class KinematicModel:
    """Base of :class:`XYTable` and :class:`TableTiltingAC`; ``kinematics`` names the machine type."""

    kinematics: str = ""

    def __init__(self, machine: Machine):
        if not isinstance(machine, Machine):
            raise InputError(f"{type(self).__name__} needs a Machine (see load_machine), got {type(machine).__name__}")
        if machine.kinematics != self.kinematics:
            raise InputError(f"machine {machine.name!r} has {machine.kinematics!r} kinematics; "
                             f"{type(self).__name__} models {self.kinematics!r}")
        self.machine = machine
        self.axis_names: tuple[str, ...] = AXIS_ORDER[self.kinematics]

    @property
    def n_axes(self) -> int:
        return len(self.axis_names)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.machine.name!r})"

    def check_strokes(self, Q) -> None:
        """Raise LimitError naming the axis, the first sample outside its stroke, the value and the stroke."""
        Q = _validate.as_samples(Q, "Q", self.n_axes)
        for j, spec in enumerate(self.machine.axes):
            if spec.stroke is None:
                continue
            low, high = spec.stroke
            out = (Q[:, j] < low) | (Q[:, j] > high)
            if out.any():
                k = int(np.argmax(out))
                raise LimitError(f"axis {spec.name!r} leaves its stroke [{low:g}, {high:g}] {spec.unit} at sample {k}: "
                                 f"{Q[k, j]:.9g} {spec.unit} ({int(out.sum())} of {Q.shape[0]} samples outside, "
                                 f"range {Q[:, j].min():.6g} .. {Q[:, j].max():.6g})")
