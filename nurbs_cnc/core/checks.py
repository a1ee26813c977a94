"""Scalar argument checks shared by the core: a value that must be a finite number, or a
positive one, with the message naming it (``where``) and what was given."""
from __future__ import annotations

import math

from nurbs_cnc.core.errors import InputError

__all__ = ["finite_number", "positive_number"]


def _float(value, where: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"{where} must be a number, got {value!r}") from None


def finite_number(value, where: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """``value`` as a finite float; with ``positive`` / ``nonnegative`` also > 0 / >= 0."""
    number = _float(value, where)
    if not math.isfinite(number):
        raise InputError(f"{where} must be finite, got {value!r}")
    if positive and number <= 0.0:
        raise InputError(f"{where} must be > 0, got {number!r}")
    if nonnegative and number < 0.0:
        raise InputError(f"{where} must be >= 0, got {number!r}")
    return number


def positive_number(value, where: str, *, strict: bool = True) -> float:
    """``value`` as a float that is finite and > 0 (``strict``) or >= 0, in one message."""
    number = _float(value, where)
    if not (math.isfinite(number) and (number > 0.0 if strict else number >= 0.0)):
        raise InputError(f"{where} must be finite and {'> 0' if strict else '>= 0'}, got {value!r}")
    return number
