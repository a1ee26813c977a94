"""X-Y table: the axes are the tool tip's x and y, Q = (x, y)."""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.kinematics import _validate
from nurbs_cnc.core.kinematics.base import KinematicModel
from nurbs_cnc.core.kinematics.results import InverseResult, ToolPose

_VERTICAL = np.array([0.0, 0.0, 1.0])


class XYTable(KinematicModel):
    """Identity kinematics of a two-axis table.

    A table without Z cannot follow a change of height, so the tool tip's z must be constant along
    the data (to ``z_tol`` [mm]); it is checked, then not used. Orientations, if given, must be
    the fixed tool axis [0, 0, 1] (to ``unit_tol``). :meth:`forward` puts the tip at ``z_plane``.
    """

    kinematics = "xy_table"

    def __init__(self, machine, *, z_plane: float = 0.0, z_tol: float = 1e-6, unit_tol: float = 1e-6):
        super().__init__(machine)
        if machine.offsets:
            raise InputError(f"machine {machine.name!r}: an X-Y table takes no kinematic offsets, "
                             f"got {sorted(machine.offsets)}")
        self.z_plane = float(z_plane)
        self.z_tol = float(z_tol)
        self.unit_tol = float(unit_tol)

    def inverse(self, C, O=None, *, branch: str = "auto", previous=None, path: bool = True,
                check_strokes: bool = True) -> InverseResult:
        """Q (N, 2) = C[:, :2] for tool tips C (N, 3) [mm]. ``branch``, ``previous`` and ``path`` are
        accepted for a uniform interface and have nothing to choose here."""
        C = self._checked(C, O, "C", "O")
        return self._result(C[:, :2].copy(), None, check_strokes, branch, previous)

    def inverse_derivatives(self, C_derivs, O_derivs=None, *, branch: str = "auto", previous=None,
                            path: bool = True, check_strokes: bool = True) -> InverseResult:
        """Q and its 1st-3rd u-derivatives (4, N, 2): those of x and y."""
        C_derivs = _validate.as_derivative_stack(C_derivs, "C_derivs", 3)
        O0 = None
        if O_derivs is not None:
            O_derivs = _validate.as_derivative_stack(O_derivs, "O_derivs", 3)
            O0 = O_derivs[0]
        self._checked(C_derivs[0], O0, "C_derivs[0]", "O_derivs[0]")
        derivs = C_derivs[:, :, :2].copy()
        return self._result(derivs[0], derivs, check_strokes, branch, previous)

    def forward(self, Q) -> ToolPose:
        """Tool tip (x, y, z_plane) and the fixed orientation [0, 0, 1] for Q (N, 2)."""
        Q = _validate.as_samples(Q, "Q", 2)
        tip = np.column_stack([Q, np.full(Q.shape[0], self.z_plane)])
        return ToolPose(C=tip, O=np.tile(_VERTICAL, (Q.shape[0], 1)))

    def _checked(self, C, O, c_name, o_name) -> np.ndarray:
        C = _validate.as_samples(C, c_name, 3)
        dz = np.abs(C[:, 2] - C[0, 2])
        if (dz > self.z_tol).any():
            k = int(np.argmax(dz > self.z_tol))
            raise InputError(f"{c_name}[{k}] has z = {C[k, 2]:.9g} mm but {c_name}[0] has z = {C[0, 2]:.9g} mm; an X-Y "
                             f"table has no Z axis, so z must be constant to {self.z_tol:g} mm")
        if O is not None:
            O = _validate.as_samples(O, o_name, 3)
            _validate.same_length(C.shape[0], O, o_name)
            off = np.abs(O - _VERTICAL).max(axis=1) > self.unit_tol
            if off.any():
                k = int(np.argmax(off))
                raise InputError(f"{o_name}[{k}] = {O[k].tolist()}: an X-Y table cannot tilt the tool; the orientation "
                                 "must be [0, 0, 1]")
        return C

    def _result(self, Q, derivs, check_strokes, branch, previous) -> InverseResult:
        _validate.check_branch(branch)
        _validate.as_previous(previous, self.n_axes, self.axis_names)
        if check_strokes:
            self.check_strokes(Q)
        n = Q.shape[0]
        return InverseResult(Q=Q, axis_names=self.axis_names, branch=np.ones(n, dtype=np.int8),
                             singular=np.zeros(n, dtype=bool), flips=np.zeros(0, dtype=int), derivatives=derivs)
