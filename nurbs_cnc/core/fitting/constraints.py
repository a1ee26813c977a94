"""Optional equality constraints at data points (thesis Eq. 3.42-3.43), as rows of L P = xi.

Each constraint acts at the current parameter ``u_bar_k`` of data point k (it moves with the
parameter correction) and becomes rows over the stacked control points ``x = P.reshape(-1)``:

* :class:`PositionConstraint`: C(u_bar_k) = point (default: the data point itself) (Eq. 3.42).
* :class:`DerivativeConstraint`: d^r C / du^r (u_bar_k) = value, r = 1 or 2 (Eq. 3.43): the
  thesis' tangent and curvature constraints, in the curve parameter.
* :class:`TangentConstraint`: C'(u_bar_k) parallel to a direction. This is the parameterization-
  free form of a tangent constraint; it stays linear (two rows: C' has no component along the two
  unit vectors normal to the direction).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry import design_matrix

__all__ = ["PositionConstraint", "DerivativeConstraint", "TangentConstraint", "constraint_rows",
           "validate_constraints"]


def _vector(value, d: int, what: str) -> np.ndarray:
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InputError(f"{what} must be {d} numbers: {error}") from None
    if v.shape != (d,):
        raise InputError(f"{what} must have {d} components, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{what} = {v.tolist()} is not finite")
    return v


@dataclass(frozen=True)
class PositionConstraint:
    """The curve passes through ``point`` (default: data point ``index``) at that point's parameter."""

    index: int
    point: tuple | None = None

    order = 0


@dataclass(frozen=True)
class DerivativeConstraint:
    """``d^order C / du^order`` at data point ``index`` equals ``value`` (mm / u^order), order 1 or 2."""

    index: int
    order: int
    value: tuple


@dataclass(frozen=True)
class TangentConstraint:
    """The tangent C'(u) at data point ``index`` is parallel to ``direction``."""

    index: int
    direction: tuple

    order = 1


def validate_constraints(constraints, n_points: int, d: int, *, start_order: int, end_order: int) -> tuple:
    """Check indices, orders and values; returns the constraints as a tuple.

    A constraint on an end that the end conditions already fix (the start up to ``start_order``,
    the end up to ``end_order``) would make the KKT system singular and is rejected here.
    """
    out = []
    for j, c in enumerate(constraints or ()):
        where = f"constraint {j} ({type(c).__name__})"
        if not isinstance(c, (PositionConstraint, DerivativeConstraint, TangentConstraint)):
            raise InputError(f"{where}: expected PositionConstraint, DerivativeConstraint or TangentConstraint")
        if isinstance(c.index, bool) or not isinstance(c.index, (int, np.integer)) or not 0 <= c.index < n_points:
            raise InputError(f"{where}: index {c.index!r} must be a data point index in [0, {n_points - 1}]")
        if isinstance(c, DerivativeConstraint):
            if c.order not in (1, 2):
                raise InputError(f"{where}: derivative order {c.order!r} must be 1 or 2")
            _vector(c.value, d, f"{where}: value")
        elif isinstance(c, TangentConstraint):
            v = _vector(c.direction, d, f"{where}: direction")
            if not np.linalg.norm(v) > 0:
                raise InputError(f"{where}: direction must be non-zero")
        elif c.point is not None:
            _vector(c.point, d, f"{where}: point")
        fixed_order = start_order if c.index == 0 else end_order if c.index == n_points - 1 else -1
        if c.order <= fixed_order:
            end = "start" if c.index == 0 else "end"
            raise InputError(f"{where}: the {end} point's derivatives up to order {fixed_order} are already fixed "
                             f"by the end conditions")
        out.append(c)
    return tuple(out)


def _normal_basis(direction: np.ndarray) -> np.ndarray:
    """Orthonormal vectors (d - 1, d) normal to ``direction``."""
    t = direction / np.linalg.norm(direction)
    # The last d - 1 left singular vectors of t span its orthogonal complement.
    u, _, _ = np.linalg.svd(t[:, None])
    return u[:, 1:].T


def constraint_rows(constraints, knots, degree: int, u_bar: np.ndarray,
                    q: np.ndarray) -> tuple[sp.csr_array, np.ndarray]:
    """L (r, d (n + 1)) and xi (r,) for the constraints at the current parameters."""
    d = q.shape[1]
    n_cols = (np.asarray(knots).size - degree - 1) * d
    if not constraints:
        return sp.csr_array((0, n_cols)), np.zeros(0)
    blocks, rhs = [], []
    eye = sp.identity(d, format="csr")
    for c in constraints:
        row = design_matrix(knots, degree, [u_bar[c.index]], nu=c.order)  # (1, n + 1)
        full = sp.kron(row, eye, format="csr")  # (d, d (n + 1)): C^(r)(u) = full @ x
        if isinstance(c, TangentConstraint):
            normals = _normal_basis(_vector(c.direction, d, "direction"))
            blocks.append(sp.csr_array(normals) @ full)
            rhs.append(np.zeros(normals.shape[0]))
        elif isinstance(c, DerivativeConstraint):
            blocks.append(full)
            rhs.append(_vector(c.value, d, "value"))
        else:
            blocks.append(full)
            rhs.append(q[c.index] if c.point is None else _vector(c.point, d, "point"))
    return sp.csr_array(sp.vstack(blocks, format="csr")), np.concatenate(rhs)
