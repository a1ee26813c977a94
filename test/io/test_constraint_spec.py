"""Constraint specs of `nurbs-cnc fit --constraint` and the fitter node's ``constraints``."""
from __future__ import annotations

import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting import DerivativeConstraint, PositionConstraint, TangentConstraint
from nurbs_cnc.io.constraint_spec import parse_constraint, parse_constraints


def test_each_form_parses_to_its_constraint():
    assert parse_constraint("point:4") == PositionConstraint(index=4)
    assert parse_constraint(" point:-1:1,2.5,-3 ") == PositionConstraint(index=-1, point=(1.0, 2.5, -3.0))
    assert parse_constraint("tangent:10:0,1,0") == TangentConstraint(index=10, direction=(0.0, 1.0, 0.0))
    assert parse_constraint("Derivative:-2:2:0,0") == DerivativeConstraint(index=-2, order=2, value=(0.0, 0.0))


def test_several_specs_in_one_string_or_a_list():
    one = parse_constraints("point:1; tangent:2:1,0,0;;")
    assert one == (PositionConstraint(1), TangentConstraint(2, (1.0, 0.0, 0.0)))
    assert parse_constraints(["point:1", "tangent:2:1,0,0"]) == one
    assert parse_constraints("") == () == parse_constraints(None)


@pytest.mark.parametrize("spec, message", [
    ("bogus:1", r"constraint 'bogus:1': expected point:K\[:x,y,z\], tangent:K:dx,dy,dz or derivative:K:R:x,y,z"),
    ("tangent:3", "expected point:K"),
    ("point:x", r"constraint 'point:x': point index 'x' is not an integer"),
    ("derivative:1:3:0,0,0", "derivative order 3 must be 1 or 2"),
    ("derivative:1:a:0,0,0", "derivative order 'a' is not an integer"),
    ("tangent:1:1,nope,0", r"'1,nope,0' is not a comma-separated vector of numbers"),
    ("tangent:1:1,0,0,0", "needs 2 or 3 components, got 4"),
])
def test_bad_specs_name_the_spec_and_the_fault(spec, message):
    with pytest.raises(InputError, match=message):
        parse_constraint(spec)
