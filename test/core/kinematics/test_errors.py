"""Stroke violations and bad input raise specific errors (which axis/array, which sample, what range)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nurbs_cnc.core.errors import DomainError, InputError, LimitError
from nurbs_cnc.core.kinematics import TableTiltingAC, parameter_rates, reparametrize
from nurbs_cnc.core.machine import AxisSpec, machine_from_mapping


def tilted(a, c=0.3):
    return np.array([np.sin(a) * np.sin(c), np.sin(a) * np.cos(c), np.cos(a)])


@pytest.fixture(scope="module")
def kin(trt):
    return TableTiltingAC(trt)


def poses(n=5, a=0.4):
    C = np.column_stack([np.linspace(0, 10, n), np.zeros(n), np.zeros(n)])
    O = np.tile(tilted(a), (n, 1))
    return C, O


def test_a_stroke_on_both_branches(kin):
    C, O = poses()
    O[3] = tilted(2.5)
    both = r"axis 'a' leaves its stroke \[-2.2, 2.2\] rad on both A/C branches.*sample 3"
    with pytest.raises(LimitError, match=both):
        kin.inverse(C, O)
    with pytest.raises(LimitError, match=r"axis 'a' leaves its stroke \[-2.2, 2.2\] rad at sample 3: -2.5"):
        kin.inverse(C, O, branch="negative")
    with pytest.raises(LimitError, match=r"sample 3 on both A/C branches"):
        kin.inverse(C, O, path=False)
    # Checks off: the positions are still computed (e.g. to draw them).
    assert kin.inverse(C, O, check_strokes=False).Q[3, 3] == pytest.approx(2.5)


def test_cartesian_stroke(kin):
    C, O = poses()
    C[2, 0] = 450.0
    message = r"axis 'x' leaves its stroke \[-400, 400\] mm at sample 2: -429.90142 mm \(1 of 5 samples outside"
    with pytest.raises(LimitError, match=message):
        kin.inverse(C, O)


def test_auto_uses_the_branch_inside_an_asymmetric_a_stroke(trt):
    axes = tuple(dataclasses.replace(a, stroke=(-2.2, 0.3)) if a.name == "a" else a for a in trt.axes)
    kin = TableTiltingAC(dataclasses.replace(trt, axes=axes))
    C, O = poses(a=1.0)
    res = kin.inverse(C, O)
    assert np.all(res.branch == -1) and res.axis("a") == pytest.approx(np.full(5, -1.0))
    assert np.all(kin.inverse(C, O, path=False).branch == -1)
    with pytest.raises(LimitError, match="axis 'a'"):
        kin.inverse(C, O, branch="positive")


@pytest.mark.parametrize("mutate, message", [
    (lambda C, O: C.__setitem__((3, 1), np.nan), r"C\[3\]\[1\] is nan"),
    (lambda C, O: O.__setitem__((2, 0), np.inf), r"O\[2\]\[0\] is inf"),
    (lambda C, O: O.__setitem__(1, 0.0), r"O\[1\] is the zero vector"),
    (lambda C, O: O.__setitem__(4, 2 * O[4]), r"O\[4\] = .* has norm 2; a tool orientation must be a unit vector"),
])
def test_bad_values(kin, mutate, message):
    C, O = poses()
    mutate(C, O)
    before = (C.copy(), O.copy())
    with pytest.raises(InputError, match=message):
        kin.inverse(C, O)
    assert np.array_equal(C, before[0], equal_nan=True) and np.array_equal(O, before[1])  # inputs untouched


def test_bad_shapes(kin):
    C, O = poses()
    with pytest.raises(InputError, match=r"C must have shape \(N, 3\)"):
        kin.inverse(C[:, :2], O)
    with pytest.raises(InputError, match="O has 4 samples but the positions have 5"):
        kin.inverse(C, O[:4])
    with pytest.raises(InputError, match=r"C_derivs must have shape \(4, N, 3\)"):
        kin.inverse_derivatives(np.zeros((3, 5, 3)), np.zeros((4, 5, 3)))
    with pytest.raises(InputError, match=r"Q must have shape \(N, 5\)"):
        kin.forward(np.zeros((5, 3)))
    with pytest.raises(InputError, match=r"previous must be one axis position"):
        kin.inverse(C, O, previous=[0.0, 1.0])
    with pytest.raises(InputError, match="branch must be one of"):
        kin.inverse(C, O, branch="up")


def test_orientation_derivatives_must_be_those_of_the_unit_vector(kin):
    C, O = poses()
    Cd = np.stack([C, np.ones_like(C), np.zeros_like(C), np.zeros_like(C)])
    Od = np.stack([O, 0.5 * O, np.zeros_like(O), np.zeros_like(O)])  # d/du of TA, not of TA/|TA|
    with pytest.raises(InputError, match=r"O_derivs\[1\]\[0\] is not orthogonal"):
        kin.inverse_derivatives(Cd, Od)


def test_machine_errors(trt):
    with pytest.raises(InputError, match="unknown offsets"):
        TableTiltingAC(dataclasses.replace(trt, offsets={"L_a_x": (0.0, 0.0, 0.0)}))
    xy = machine_from_mapping({"kinematics": "xy_table", "axes": {
        n: {"unit": "mm", "stroke": [0, 1], "velocity": 1, "acceleration": 1, "jerk": 1} for n in "xy"}})
    with pytest.raises(InputError, match="has 'xy_table' kinematics; TableTiltingAC models 'table_tilting_ac'"):
        TableTiltingAC(xy)
    with pytest.raises(InputError, match="needs a Machine"):
        TableTiltingAC("five_axis_trt")
    assert isinstance(trt.axes[0], AxisSpec)


def test_arc_length_errors():
    Cd = np.zeros((4, 3, 3))
    Cd[1, :, 0] = [1.0, 0.0, 2.0]
    with pytest.raises(DomainError, match=r"\|C'\(u\)\| = 0 at sample 1"):
        parameter_rates(Cd)
    with pytest.raises(InputError, match=r"rates must have shape \(3, 3\)"):
        reparametrize(np.zeros((4, 3, 5)), np.zeros((2, 3)))
