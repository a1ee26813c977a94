"""The shared scalar checks: messages name the value and say what was wrong."""
from __future__ import annotations

import math

import pytest

from nurbs_cnc.core.checks import finite_number, positive_number
from nurbs_cnc.core.errors import InputError


def test_finite_number():
    assert finite_number("2.5", "x") == 2.5 and finite_number(0, "x", nonnegative=True) == 0.0
    for value, flags, message in ((None, {}, "x must be a number, got None"),
                                  (math.inf, {}, "x must be finite, got inf"),
                                  (0.0, {"positive": True}, "x must be > 0, got 0.0"),
                                  (-1, {"nonnegative": True}, "x must be >= 0, got -1.0")):
        with pytest.raises(InputError, match=message):
            finite_number(value, "x", **flags)


def test_positive_number():
    assert positive_number(3, "y") == 3.0 and positive_number(0.0, "y", strict=False) == 0.0
    for value, strict, message in (("a", True, "y must be a number, got 'a'"),
                                   (0.0, True, "y must be finite and > 0, got 0.0"),
                                   (math.nan, False, "y must be finite and >= 0, got nan"),
                                   (-0.5, False, "y must be finite and >= 0, got -0.5")):
        with pytest.raises(InputError, match=message):
            positive_number(value, "y", strict=strict)
