"""Input checks shared by the kinematic models.

Every check names the array, the first offending sample and the accepted range, and copies
nothing the caller owns (inputs are read, never modified).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.kinematics.branches import BRANCHES


def _first_nonfinite(values: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        index = np.argwhere(bad)[0]
        where = "".join(f"[{i}]" for i in index)
        raise InputError(f"{name}{where} is {float(values[tuple(index)])}; all entries must be finite numbers")


def as_samples(values, name: str, width: int) -> np.ndarray:
    """``values`` as a float array (N, width); one sample (width,) is promoted to (1, width)."""
    array = np.asarray(values, dtype=float)
    if array.ndim == 1 and array.shape[0] == width:
        array = array[np.newaxis, :]
    if array.ndim != 2 or array.shape[1] != width or array.shape[0] == 0:
        raise InputError(f"{name} must have shape (N, {width}) with N >= 1, got {np.shape(values)}")
    _first_nonfinite(array, name)
    return array


def as_derivative_stack(values, name: str, width: int) -> np.ndarray:
    """A value and its 1st-3rd derivatives in u, shape (4, N, width)."""
    array = np.asarray(values, dtype=float)
    if array.ndim != 3 or array.shape[0] != 4 or array.shape[2] != width or array.shape[1] == 0:
        raise InputError(f"{name} must have shape (4, N, {width}) (value, 1st, 2nd, 3rd derivative), "
                         f"got {np.shape(values)}")
    _first_nonfinite(array, name)
    return array


def check_unit(O: np.ndarray, name: str, tol: float) -> None:
    """Tool orientations must be unit vectors to ``tol``; a zero vector gets its own message."""
    norm = np.linalg.norm(O, axis=1)
    zero = norm < 1e-12
    if zero.any():
        k = int(np.argmax(zero))
        raise InputError(f"{name}[{k}] is the zero vector; a tool orientation must be a unit vector")
    off = np.abs(norm - 1.0) > tol
    if off.any():
        k = int(np.argmax(off))
        raise InputError(f"{name}[{k}] = {O[k].tolist()} has norm {norm[k]:.12g}; a tool orientation must be "
                         f"a unit vector (|norm - 1| <= {tol:g}); normalize it first")


def check_tangent(O_derivs: np.ndarray, name: str, tol: float) -> None:
    """d/du of a unit vector is orthogonal to it; catches raw tool-axis derivatives passed by mistake."""
    O, O1 = O_derivs[0], O_derivs[1]
    dot = np.abs(np.einsum("ni,ni->n", O, O1))
    bad = dot > tol * (1.0 + np.linalg.norm(O1, axis=1))
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"{name}[1][{k}] is not orthogonal to {name}[0][{k}] (O.O' = {dot[k]:.3g}); pass the "
                         "derivatives of the unit orientation O = TA/|TA| (Eq. 4.51), not of the tool axis TA")


def same_length(n: int, other: np.ndarray, name: str) -> None:
    if other.shape[-2] != n:
        raise InputError(f"{name} has {other.shape[-2]} samples but the positions have {n}")


def check_branch(branch: str) -> str:
    if branch not in BRANCHES:
        raise InputError(f"branch must be one of {BRANCHES}, got {branch!r}")
    return branch


def as_previous(previous, n_axes: int, axis_names: tuple[str, ...]) -> np.ndarray | None:
    if previous is None:
        return None
    array = np.asarray(previous, dtype=float)
    if array.shape != (n_axes,):
        raise InputError(f"previous must be one axis position {axis_names}, shape ({n_axes},), got {array.shape}")
    _first_nonfinite(array, "previous")
    return array
