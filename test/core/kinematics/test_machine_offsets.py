"""Kinematic offsets in the machine files (nurbs_cnc.core.machine)."""
from __future__ import annotations

import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.machine import OFFSET_KEYS, available_machines, load_machine, machine_from_mapping


def five_axis(offsets):
    axes = {n: {"unit": "rad" if n in "ac" else "mm", "stroke": None, "velocity": 1, "acceleration": 1, "jerk": 1}
            for n in "xyzac"}
    return {"kinematics": "table_tilting_ac", "axes": axes, "offsets": offsets}


def test_shipped_machines_load_with_their_offsets():
    assert {"xy_table", "lamb_xy", "five_axis_trt"} <= set(available_machines())
    trt = load_machine("five_axis_trt")
    assert set(trt.offsets) == set(OFFSET_KEYS["table_tilting_ac"])
    assert all(trt.offset(k) == (0.0, 0.0, 0.0) for k in OFFSET_KEYS["table_tilting_ac"])  # spiral default
    assert load_machine("xy_table").offsets == {}


def test_missing_offsets_are_zero_and_unknown_ones_rejected():
    m = machine_from_mapping(five_axis({"L_a_c": [0, 0, -50]}))
    assert m.offset("L_a_c") == (0.0, 0.0, -50.0) and m.offset("L_c_w") == (0.0, 0.0, 0.0)
    with pytest.raises(InputError, match="has no offset 'L_x'"):
        m.offset("L_x")
    with pytest.raises(InputError, match=r"<mapping>: unknown offset 'L_ac'; a table_tilting_ac machine takes"):
        machine_from_mapping(five_axis({"L_ac": [0, 0, 1]}))
    with pytest.raises(InputError, match=r"offsets.L_a_c must be three finite numbers"):
        machine_from_mapping(five_axis({"L_a_c": [0, 1]}))
