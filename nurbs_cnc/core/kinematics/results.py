"""Result objects of the kinematic models (one object per call, with a clear status)."""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class IKStatus(enum.Enum):
    OK = "ok"
    SINGULAR = "singular"  # some samples on the A = 0 pole: C held there (see InverseResult.singular)


class ToolPose(NamedTuple):
    """Tool tip C (N, 3) [mm] and unit tool orientation O (N, 3), both in the workpiece frame."""

    C: np.ndarray
    O: np.ndarray


@dataclass(frozen=True)
class InverseResult:
    """Axis positions for a batch of tool poses.

    Q: (N, n_axes) in ``axis_names`` order [mm, rad]. derivatives: (4, N, n_axes), Q and its 1st-3rd
    derivatives in the curve parameter u, or None when only positions were asked for. branch: (N,)
    int8, +1 on the A >= 0 branch of Eq. 4.33, -1 on (-A, C + pi), all +1 for an X-Y table.
    singular: (N,) bool, samples on the pole where C is held. flips: indices where the branch changes.
    """

    Q: np.ndarray
    axis_names: tuple[str, ...]
    branch: np.ndarray
    singular: np.ndarray
    flips: np.ndarray
    derivatives: np.ndarray | None = None

    @property
    def status(self) -> IKStatus:
        return IKStatus.SINGULAR if self.singular.any() else IKStatus.OK

    def axis(self, name: str) -> np.ndarray:
        """Positions (N,) of one axis by name."""
        return self.Q[:, self.axis_names.index(name)]
