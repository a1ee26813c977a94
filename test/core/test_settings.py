"""The settings schema: one declaration per setting, and the two forms of a value (internal in the
dataclass, external on ROS / in params files, where 0.0 or '' stands for unset)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import FeedLimits
from nurbs_cnc.core.feed.limits import V_MAX
from nurbs_cnc.core.fitting import FitOptions
from nurbs_cnc.core.fitting.options import CLOSED
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.core.settings import Setting, field_names, settings_of
from nurbs_cnc.pipeline.config import RUN_SETTINGS, RunConfig


def test_a_number_is_checked_against_its_range_with_unit_and_value_in_the_message():
    s = Setting("lookahead", float, 0.5, "how far", unit="s", low=0.0, low_open=True, high=10.0)
    assert s.check(3) == 3.0 and isinstance(s.check(3), float)          # an int is a float
    assert s.check(10.0) == 10.0
    for bad in (0.0, 10.5, float("nan"), True, "1"):
        with pytest.raises(InputError, match=r"lookahead must be a finite number in \(0, 10\] \[s\], got"):
            s.check(bad)


def test_unset_has_an_external_value_and_round_trips():
    assert V_MAX.optional and V_MAX.unset == 0.0
    assert V_MAX.internal(0.0) is None and V_MAX.internal(0) is None and V_MAX.internal(None) is None
    assert V_MAX.external(None) == 0.0 and V_MAX.external(200) == 200.0
    assert V_MAX.check_external(200) == 200.0
    with pytest.raises(InputError, match=r"v_max must be a finite number > 0 \[mm/s\], got -1.0"):
        V_MAX.check_external(-1.0)
    assert V_MAX.internal(False) is False          # a bool is no unset 0.0 ...
    with pytest.raises(InputError, match="v_max must be a finite number"):
        V_MAX.check(False)                         # ... and no number


def test_words_map_external_words_to_internal_values():
    assert [CLOSED.internal(w) for w in ("auto", "yes", "no")] == [None, True, False]
    assert CLOSED.internal(True) is True           # YAML reads `yes` as true
    assert [CLOSED.external(v) for v in (None, True, False)] == ["auto", "yes", "no"]
    with pytest.raises(InputError, match="closed must be one of auto, yes, no, got 'maybe'"):
        CLOSED.internal("maybe")


def test_a_declared_default_must_pass_its_own_check():
    with pytest.raises(InputError, match="must be a finite number >= 0"):
        Setting("bad", float, -1.0, "x", low=0.0)
    with pytest.raises(TypeError):
        Setting("bad", list, [], "x")


def test_every_dataclass_field_default_is_its_settings_default():
    for cls in (RunConfig, FitOptions, FeedLimits):
        names = field_names(cls)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for setting in settings_of(cls):
            f = fields[names[setting.name]]
            if f.default is not dataclasses.MISSING:
                assert f.default == setting.default, (cls.__name__, setting.name)


def test_one_declaration_per_setting_name():
    """RunConfig reuses the feed core's declarations: the same objects, not copies."""
    run = {s.name: s for s in RUN_SETTINGS}
    feed = {s.name: s for s in settings_of(FeedLimits)}
    for name in ("v_max", "a_max", "j_max", "chord_error", "k_star"):
        assert run[name] is feed[name]
    assert field_names(FeedLimits)["v_max"] == "V_max"
    assert len({s.name for s in RUN_SETTINGS}) == len(RUN_SETTINGS)


def test_unset_limits_come_from_the_slowest_linear_drive():
    for name in ("xy_table", "five_axis_trt", "lamb_xy"):
        machine = load_machine(name)
        linear = [a for a in machine.axes if a.unit == "mm"]
        limits = FeedLimits.for_machine(machine)
        assert limits.V_max == min(a.velocity for a in linear)
        assert limits.A_max == 0.5 * min(a.acceleration for a in linear)
        assert limits.J_max == 0.5 * min(a.jerk for a in linear)
        assert limits.Ts == machine.sample_time
        # the default never asks more of a linear drive than it gives
        assert all(limits.V_max <= a.velocity and limits.A_max <= a.acceleration for a in linear)
    five = FeedLimits.for_machine(load_machine("five_axis_trt"), v_max=200.0, thesis_curve=True, ts=0.002)
    assert (five.V_max, five.A_max, five.J_max, five.scales, five.Ts) == (200.0, 1000.0, 15000.0, (1.0,), 0.002)


def _inside_and_outside(setting: Setting):
    """Values the declaration accepts and refuses at its bounds."""
    inside, outside = [], []
    step = (lambda v: v + 1) if setting.type is int else (lambda v: float(np.nextafter(v, np.inf)))
    back = (lambda v: v - 1) if setting.type is int else (lambda v: float(np.nextafter(v, -np.inf)))
    if setting.low is not None:
        (outside if setting.low_open else inside).append(setting.type(setting.low))
        inside.append(step(setting.type(setting.low)))
        outside.append(back(setting.type(setting.low)))
    if setting.high is not None:
        inside.append(setting.type(setting.high))
        outside.append(step(setting.type(setting.high)))
    if setting.choices:
        inside += list(setting.choices)
        outside.append("no-such-choice")
    return inside, outside


@pytest.mark.parametrize("cls", [FitOptions, FeedLimits])
def test_the_core_validators_agree_with_the_declared_ranges(cls):
    """FitOptions and FeedLimits keep their own checks (with the thesis' reasons in the messages):
    they accept and refuse exactly what their settings declare, at every bound."""
    required = {"V_max": 100.0, "A_max": 1000.0, "J_max": 1e4} if cls is FeedLimits else {}
    names = field_names(cls)
    has_default = {f.name for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
    for setting in settings_of(cls):
        inside, outside = _inside_and_outside(setting)
        for value in inside:
            cls(**{**required, names[setting.name]: value})
            setting.check(value)
        for value in outside:
            with pytest.raises(InputError):
                cls(**{**required, names[setting.name]: value})
            with pytest.raises(InputError):
                setting.check(value)
        if setting.optional and names[setting.name] in has_default:     # FeedLimits.for_machine fills V_max
            cls(**{**required, names[setting.name]: None})
