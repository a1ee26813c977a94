"""Factory: machine sections -> plants and controllers, spec merging, specific errors."""
from __future__ import annotations

import dataclasses

import pytest

from nurbs_cnc.core.control import (CONTROLLER_TYPES, LoopShaping, PolePlacement, SlidingMode, build_axes,
                                    build_controllers, build_plants, drive_dynamics, drive_gain_from_loop_shaping,
                                    resolve_spec)
from nurbs_cnc.core.errors import InputError

from .conftest import TS


def test_lamb_gain_is_backed_out_from_table_5_2(lamb):
    """The Ka_Kt_Ke in lamb_xy.yaml is the value for which Table 5.2 crosses over at w_c."""
    for axis, (j, b, kp, ki, wc) in {"x": (0.030, 0.0253, 2.883, 2.0, 20.0),
                                     "y": (0.022, 0.0237, 1.969, 1.5, 15.0)}.items():
        gain = drive_gain_from_loop_shaping(j, b, kp, 4.0, wc, ki, TS, "euler")
        dyn = drive_dynamics(lamb, axis)
        assert j / dyn.m == pytest.approx(gain, rel=1e-6)
        assert b / dyn.c == pytest.approx(gain, rel=1e-6)


@pytest.mark.parametrize("name", ["xy_table", "five_axis", "lamb"])
def test_every_machine_builds_its_default_and_alternatives(request, name):
    machine = request.getfixturevalue(name)
    plants = build_plants(machine)
    assert tuple(plants) == machine.axis_names
    for axis, plant in plants.items():
        assert plant.sample_time == machine.sample_time
        assert plant.encoder_resolution == machine.plant["encoder_resolution"][axis]
        assert plant.dac_limit == 10.0
    for kind in ("loop_shaping", "lead_lag", "pole_placement"):
        axes = build_axes(machine, kind)
        assert all(a.analysis.stable for a in axes.values())
        assert all(a.controller.kind == kind for a in axes.values())


def test_lamb_uses_tables_5_2_to_5_4(lamb):
    ls = build_controllers(lamb)
    assert isinstance(ls["x"], LoopShaping) and ls["x"].kc == 2.883 and ls["y"].ki == 1.5
    assert ls["x"].discretization == "euler" and ls["x"].feedforward_mode == "velocity_acceleration"
    pp = build_controllers(lamb, "pole_placement")
    assert isinstance(pp["y"], PolePlacement)
    sm = build_controllers(lamb, "sliding_mode")
    assert isinstance(sm["y"], SlidingMode) and (sm["y"].lam, sm["y"].ks, sm["y"].d_max) == (13.0, 0.8, 3.52)


def test_spec_overrides_replace_the_design_and_merge_options(lamb, five_axis):
    spec = resolve_spec(lamb, {"type": "loop_shaping", "crossover_rad_s": 25.0})
    assert spec == {"type": "loop_shaping", "discretization": "euler", "feedforward": "velocity_acceleration",
                    "crossover_rad_s": 25.0}
    ctrl = build_controllers(lamb, spec)["x"]
    assert ctrl.crossover == 25.0 and ctrl.discretization == "euler"
    spec = resolve_spec(five_axis, {"feedforward": "velocity"})
    assert spec == {"type": "loop_shaping", "bandwidth_hz": 15.0, "phase_margin_deg": 60.0, "feedforward": "velocity"}


def test_errors_name_what_is_wrong(lamb, five_axis):
    with pytest.raises(InputError, match=r"unknown controller type 'lqr'; accepted: pid, lead_lag"):
        resolve_spec(lamb, "lqr")
    with pytest.raises(InputError, match=r"unknown parameter 'kpp' for loop_shaping"):
        resolve_spec(lamb, {"type": "loop_shaping", "kpp": 1.0})
    with pytest.raises(InputError, match=r"names axis 'z' which machine 'lamb_xy' does not have"):
        build_controllers(lamb, {"type": "pole_placement", "natural_frequency_rad_s": {"x": 50, "z": 40}})
    with pytest.raises(InputError, match=r"has no value for axis 'y'"):
        build_controllers(lamb, {"type": "pole_placement", "natural_frequency_rad_s": {"x": 50}})
    with pytest.raises(InputError, match=r"explicit gains \(kc\) and the design target 'bandwidth_hz'"):
        build_controllers(lamb, {"type": "loop_shaping", "kc": 2.0, "ki": 2.0, "alpha": 4.0,
                                 "crossover_rad_s": 20.0, "bandwidth_hz": 5.0})
    with pytest.raises(InputError, match=r"missing parameter 'lambda'"):
        build_controllers(five_axis, "sliding_mode")
    broken = dataclasses.replace(lamb, plant={**lamb.plant, "axes": {"x": {"J_kgm2": 0.03}, "y": {}}})
    with pytest.raises(InputError, match=r"plant.axes.x must have exactly the keys of one form"):
        build_plants(broken)
    flat = dataclasses.replace(lamb, controller={"type": "loop_shaping", "bandwidth_hz": 10.0})
    with pytest.raises(InputError, match=r"controller: unknown key 'bandwidth_hz'; expected 'type' and per-type"):
        build_controllers(flat)
    assert set(CONTROLLER_TYPES) == {"pid", "lead_lag", "loop_shaping", "pole_placement", "sliding_mode"}


def test_plant_and_machine_sample_time_must_agree(lamb):
    from nurbs_cnc.core.control import DrivePlant, build_controller

    odd = DrivePlant(drive_dynamics(lamb, "x"), 0.002, name="x")
    with pytest.raises(InputError, match=r"plant sample time 0.002 s differs from machine 'lamb_xy'"):
        build_controller(lamb, "x", plant=odd)
