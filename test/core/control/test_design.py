"""Design helpers: crossover, phase margin and bandwidth confirmed with python-control on the
discrete loop rebuilt from the coefficients; Table 5.2-5.3; rejection of unstable designs."""
from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest

from nurbs_cnc.core.control import (LoopShaping, UnstableDesignError, build_controller, check_stability,
                                    design_lead_lag, design_loop_shaping, design_pole_placement, drive_dynamics)
from nurbs_cnc.core.errors import InputError

from .conftest import TS, ct_bandwidth, ct_lead_lag, ct_loop_shaping, ct_plant


def ct_margins(controller_tf, dyn):
    loop = controller_tf * ct_plant(dyn)
    with warnings.catch_warnings():
        # python-control falls back from its polynomial method (off by ~3e-4 deg on these loops)
        # to its frequency-response method and says so; the fallback is the accurate one.
        warnings.filterwarnings("ignore", message="stability_margins: Falling back")
        gm, pm, wcg, wcp = ct.margin(loop)
    return pm, wcp, ct.feedback(loop, 1)


@pytest.mark.parametrize("machine_name, target_hz", [("xy_table", 10.0), ("five_axis", 15.0)])
def test_loop_shaping_meets_crossover_margin_and_bandwidth(request, machine_name, target_hz):
    machine = request.getfixturevalue(machine_name)
    for axis in machine.axis_names:
        dyn = drive_dynamics(machine, axis)
        d = design_loop_shaping(dyn, TS, bandwidth_hz=target_hz, phase_margin_deg=60.0)
        assert d.ki == pytest.approx(0.1 * d.crossover, rel=1e-15)        # K_i = w_c/10
        pm, wcp, closed = ct_margins(ct_loop_shaping(d.kc, d.alpha, d.crossover, d.ki, "tustin"), dyn)
        assert pm >= 60.0, axis
        assert pm < 60.001, axis
        assert wcp == pytest.approx(d.crossover, rel=1e-6), axis
        assert ct_bandwidth(closed) / (2 * math.pi) == pytest.approx(target_hz, rel=1e-6), axis
        assert np.all(np.abs(ct.poles(closed)) < 1.0)


@pytest.mark.parametrize("method", ["tustin", "euler"])
def test_loop_shaping_at_a_given_crossover(lamb, method):
    dyn = drive_dynamics(lamb, "y")
    d = design_loop_shaping(dyn, TS, crossover=15.0, phase_margin_deg=60.0, discretization=method)
    pm, wcp, _ = ct_margins(ct_loop_shaping(d.kc, d.alpha, d.crossover, d.ki, method), dyn)
    assert 60.0 <= pm < 60.001 and wcp == pytest.approx(15.0, rel=1e-6)


def test_lead_lag_design_eq_5_12_to_5_15(five_axis):
    dyn = drive_dynamics(five_axis, "z")
    d = design_lead_lag(dyn, TS, crossover=50.0, phase_margin_deg=60.0)
    assert d.tc == pytest.approx(1.0 / (50.0 * math.sqrt(d.alpha)), rel=1e-14)          # Eq. 5.13
    assert math.sin(math.radians(d.lead_phase_deg)) == pytest.approx((d.alpha - 1) / (d.alpha + 1))
    pm, wcp, _ = ct_margins(ct_lead_lag(d.kc, d.alpha, d.tc, d.ki, "tustin"), dyn)
    assert 60.0 <= pm < 60.001 and wcp == pytest.approx(50.0, rel=1e-6)
    # Eq. 5.14 on the continuous loop gives nearly the same lead: the discrete loop only adds the
    # ZOH's half-sample lag w_c Ts / 2 and Tustin's frequency warp.
    g = dyn.m * (1j * 50.0) ** 2 + dyn.c * 1j * 50.0
    phi_cont = math.radians(-120.0) - np.angle(1 / g) - np.angle(1 + d.ki / (1j * 50.0))
    assert math.degrees(phi_cont) == pytest.approx(d.lead_phase_deg, abs=math.degrees(50.0 * TS / 2) + 0.05)


def test_table_5_2_reproduced_on_lamb(lamb):
    """Kc of Table 5.2 follows from the backed-out drive gain (by construction); K_i = w_c/10 and
    the phase margin do not: alpha = 4 gives 57.6 / 59.5 deg, a 60 deg design needs 4.40 / 4.07."""
    table = {"x": (2.883, 2.0, 20.0), "y": (1.969, 1.5, 15.0)}
    for axis, (kp, ki, wc) in table.items():
        dyn = drive_dynamics(lamb, axis)
        fixed = design_loop_shaping(dyn, TS, crossover=wc, alpha=4.0, discretization="euler")
        assert fixed.kc == pytest.approx(kp, rel=1e-5)
        assert fixed.ki == pytest.approx(ki, rel=1e-12)
        pm, wcp, _ = ct_margins(ct_loop_shaping(fixed.kc, 4.0, wc, fixed.ki, "euler"), dyn)
        assert 57.0 < pm < 60.0
        free = design_loop_shaping(dyn, TS, crossover=wc, phase_margin_deg=60.0, discretization="euler")
        assert 4.0 < free.alpha < 4.5
        assert free.kc == pytest.approx(kp, rel=0.1)


@pytest.mark.parametrize("cancel", [False, True])
def test_pole_placement_design_table_5_3(lamb, cancel):
    for axis, wn in (("x", 50.0), ("y", 40.0)):
        dyn = drive_dynamics(lamb, axis)
        d = design_pole_placement(dyn, TS, natural_frequency=wn, damping=0.9, cancel_zeros=cancel)
        s = np.roots([1.0, 2 * 0.9 * wn, wn * wn])
        for p in np.exp(s * TS):
            assert np.min(np.abs(d.analysis.poles - p)) < 1e-8
        assert d.analysis.stable


def test_pole_placement_from_bandwidth(xy_table):
    dyn = drive_dynamics(xy_table, "y")
    d = design_pole_placement(dyn, TS, bandwidth_hz=10.0, damping=0.9)
    ctrl = d.controller()
    rn, rd = ctrl.reference_tf()
    sn, _ = ctrl.feedback_tf()
    g = ct_plant(dyn)
    closed = ct.tf(rn, rd, TS) * g / (1 + ct.tf(sn, rd, TS) * g)
    assert ct_bandwidth(ct.minreal(closed, verbose=False)) / (2 * math.pi) == pytest.approx(10.0, rel=1e-6)


def test_unstable_gains_are_rejected_with_pole_radius(five_axis):
    dyn = drive_dynamics(five_axis, "x")
    too_hot = LoopShaping(400.0, 4.0, 60.0, 6.0, TS)
    with pytest.raises(UnstableDesignError, match=r"radius \d+\.\d+ >= 1.*phase margin") as info:
        check_stability(dyn, TS, too_hot, axis="x")
    assert info.value.analysis.pole_radius >= 1.0
    assert max(abs(p) for p in ct.poles(ct.feedback(ct_loop_shaping(400.0, 4.0, 60.0, 6.0, "tustin")
                                                    * ct_plant(dyn), 1))) >= 1.0
    with pytest.raises(UnstableDesignError, match=r"axis 'x': sliding_mode design is unstable"):
        build_controller(five_axis, "x", {"type": "sliding_mode", "lambda": 40.0, "ks": 50.0, "rho": 0.1,
                                          "d_min": -1.0, "d_max": 1.0})


def test_unreachable_targets_are_explained(five_axis):
    dyn = drive_dynamics(five_axis, "x")
    with pytest.raises(InputError, match=r"phase margin of 85.0 deg is out of reach at crossover 1500"):
        design_loop_shaping(dyn, TS, crossover=1500.0, phase_margin_deg=85.0)
    with pytest.raises(InputError, match=r"exactly one of crossover or bandwidth_hz, got both"):
        design_loop_shaping(dyn, TS, crossover=50.0, bandwidth_hz=10.0)
    with pytest.raises(InputError, match=r"too close to Nyquist"):
        design_loop_shaping(dyn, TS, bandwidth_hz=300.0)
    with pytest.raises(InputError, match=r"controller sample time 0.002 s differs from the plant's 0.001 s"):
        check_stability(dyn, TS, LoopShaping(1.0, 4.0, 60.0, 6.0, 0.002))
