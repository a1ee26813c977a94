"""Fit constraints written as text, for the command line and the fitter node's parameter.

    point:K              the curve passes through data point K (Eq. 3.42)
    point:K:x,y,z        ... through the given point [mm] at data point K's parameter
    tangent:K:dx,dy,dz   C'(u) at data point K is parallel to the direction
    derivative:K:R:x,y,z d^R C / du^R at data point K equals the vector (R = 1 or 2; Eq. 3.43)

K counts from 0; a negative K counts from the end (-1: the last point). Several specs are
separated by ';' in one string (the node parameter ``constraints``).
"""
from __future__ import annotations

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting import DerivativeConstraint, PositionConstraint, TangentConstraint
from nurbs_cnc.core.fitting.options import CONSTRAINTS, FORMS

__all__ = ["CONSTRAINTS", "FORMS", "parse_constraint", "parse_constraints"]


def _int(text: str, what: str, spec: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise InputError(f"constraint {spec!r}: {what} {text!r} is not an integer") from None


def _vector(text: str, spec: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"constraint {spec!r}: {text!r} is not a comma-separated vector of numbers") from None
    if len(values) not in (2, 3):
        raise InputError(f"constraint {spec!r}: the vector {text!r} needs 2 or 3 components, got {len(values)}")
    return values


def parse_constraint(spec: str):
    """One spec -> PositionConstraint / TangentConstraint / DerivativeConstraint (see module doc)."""
    parts = spec.strip().split(":")
    kind = parts[0].strip().lower()
    if kind == "point" and len(parts) in (2, 3):
        point = _vector(parts[2], spec) if len(parts) == 3 else None
        return PositionConstraint(index=_int(parts[1], "point index", spec), point=point)
    if kind == "tangent" and len(parts) == 3:
        return TangentConstraint(index=_int(parts[1], "point index", spec), direction=_vector(parts[2], spec))
    if kind == "derivative" and len(parts) == 4:
        order = _int(parts[2], "derivative order", spec)
        if order not in (1, 2):
            raise InputError(f"constraint {spec!r}: derivative order {order} must be 1 or 2")
        return DerivativeConstraint(index=_int(parts[1], "point index", spec), order=order,
                                    value=_vector(parts[3], spec))
    raise InputError(f"constraint {spec!r}: expected {FORMS}")


def parse_constraints(specs) -> tuple:
    """A ';'-separated string, or a sequence of specs (each may hold several) -> a tuple of constraints."""
    items = [specs] if isinstance(specs, str) else list(specs or ())
    return tuple(parse_constraint(s) for item in items for s in item.split(";") if s.strip())
