"""Batch closed loop on the step objects: feedforward gain, determinism, lockstep equality."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.control import DrivePlant, LoopShaping, build_axes, drive_dynamics, simulate
from nurbs_cnc.core.errors import InputError

from .conftest import TS


def quintic(n, stroke):
    """Rest-to-rest quintic over n samples: position, velocity, acceleration, (n, len(stroke))."""
    t_end = (n - 1) * TS
    s = np.linspace(0.0, 1.0, n)[:, None]
    stroke = np.asarray(stroke, dtype=float)[None, :]
    pos = stroke * (10 * s**3 - 15 * s**4 + 6 * s**5)
    vel = stroke * (30 * s**2 - 60 * s**3 + 30 * s**4) / t_end
    acc = stroke * (60 * s - 180 * s**2 + 120 * s**3) / t_end**2
    return pos, vel, acc


def run(machine, spec, reference, **options):
    axes = build_axes(machine, spec, **options)
    return simulate({k: a.plant for k, a in axes.items()}, {k: a.controller for k, a in axes.items()}, *reference)


@pytest.mark.parametrize("kind", ["quintic", "sine"])
def test_feedforward_cuts_5_axis_tracking_error_tenfold(five_axis, kind):
    n, stroke = 1200, [40.0, -30.0, 20.0, 0.8, 1.5]
    if kind == "quintic":
        pad = np.zeros((300, 5))
        p, v, a = quintic(n - 300, stroke)
        reference = (np.vstack([p, p[-1:] + pad]), np.vstack([v, pad]), np.vstack([a, pad]))
    else:
        t = TS * np.arange(n)[:, None]
        w = 2 * np.pi * 1.5
        amp = np.asarray(stroke) / 4
        reference = (amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t))
    spec = {"type": "loop_shaping", "bandwidth_hz": 15.0}
    plain = run(five_axis, {**spec, "feedforward": "none"}, reference)
    fed = run(five_axis, {**spec, "feedforward": "velocity_acceleration"}, reference)
    assert plain.status == fed.status == "ok"
    ratio = plain.max_tracking_error / fed.max_tracking_error
    assert np.all(ratio >= 10.0), ratio
    resolution = np.array([five_axis.plant["encoder_resolution"][a] for a in five_axis.axis_names])
    assert np.all(fed.max_tracking_error < 2 * resolution)   # down to the encoder


def test_same_inputs_give_bit_identical_outputs(lamb):
    p, v, a = quintic(800, [30.0, 20.0])
    first = run(lamb, "sliding_mode", (p, v, a))
    second = run(lamb, "sliding_mode", (p, v, a))
    for field in ("positions", "velocities", "measured", "efforts", "tracking_error"):
        assert np.array_equal(getattr(first, field), getattr(second, field)), field


@pytest.mark.parametrize("kind", ["loop_shaping", "pole_placement", "sliding_mode"])
def test_lockstep_message_loop_equals_batch(lamb, kind):
    """What the servo and plant nodes do, one message per step over all axes, in fresh objects."""
    p, v, a = quintic(600, [25.0, -15.0])
    batch = run(lamb, kind, (p, v, a))
    axes = build_axes(lamb, kind)
    meas = {k: ax.plant.reset(p[0, j], v[0, j]) for j, (k, ax) in enumerate(axes.items())}
    positions = np.empty_like(p)
    for step in range(p.shape[0]):
        efforts = {}
        for j, (k, ax) in enumerate(axes.items()):           # servo nodes
            positions[step, j] = ax.plant.position
            efforts[k] = ax.controller.step((p[step, j], v[step, j], a[step, j]), meas[k])
        for k, ax in axes.items():                             # plant node
            meas[k] = ax.plant.step(efforts[k])
    assert np.array_equal(positions, batch.positions)


def test_saturation_is_reported(five_axis):
    p, v, a = quintic(200, [200.0, 0.0, 0.0, 0.0, 0.0])        # m a_max = 47 V: beyond the 10 V DAC
    res = run(five_axis, {"type": "loop_shaping", "feedforward": "velocity_acceleration"}, (p, v, a))
    assert res.status == "saturated" and res.saturated[:, 0].any() and not res.saturated[:, 1:].any()
    assert np.max(np.abs(res.efforts)) == 10.0


def test_defaults_and_disturbance(five_axis):
    dyn = drive_dynamics(five_axis, "x")
    plant, ctrl = DrivePlant(dyn, TS, name="x"), LoopShaping(1.35, 4.2, 59.4, 5.94, TS)
    res = simulate([plant], [ctrl], np.zeros(3000), disturbance=np.full(3000, 0.2))
    assert res.axis_names == ("x",)
    assert res.tracking_error[300] > 1e-3 and abs(res.tracking_error[-1]) < 1e-5   # integrator rejects it


def test_input_errors_are_specific(five_axis):
    dyn = drive_dynamics(five_axis, "x")
    plant, ctrl = DrivePlant(dyn, TS, name="x"), LoopShaping(1.35, 4.2, 59.4, 5.94, TS)
    with pytest.raises(InputError, match=r"positions must have shape \(N >= 1, 1\)"):
        simulate([plant], [ctrl], np.zeros((10, 2)))
    bad = np.zeros(10)
    bad[4] = np.nan
    with pytest.raises(InputError, match=r"positions\[4, 0\] \(sample 4, axis 0\) is not finite"):
        simulate([plant], [ctrl], bad)
    with pytest.raises(InputError, match=r"axis 'x': controller sample time 0.002 s differs"):
        simulate([plant], [LoopShaping(1.35, 4.2, 59.4, 5.94, 0.002)], np.zeros(10))
    with pytest.raises(InputError, match=r"1 plants but 2 controllers"):
        simulate([plant], [ctrl, ctrl], np.zeros(10))
