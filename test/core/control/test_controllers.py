"""Controllers: each step object equals an independently built python-control loop, the
discrete forms are the thesis' equations, feedforward and anti-windup do their job."""
from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from nurbs_cnc.core.control import (PID, DrivePlant, InversePlantFeedforward, LeadLag, LoopShaping,
                                    PolePlacement, SlidingMode, closed_loop_tf, design_rst, drive_dynamics,
                                    simulate)
from nurbs_cnc.core.errors import InputError

from .conftest import TS, ct_lead_lag, ct_loop_shaping, ct_pid, ct_plant, step_objects_response

@pytest.fixture(scope="module")
def dyn(five_axis):
    return drive_dynamics(five_axis, "x")


def reference_signal(n=1500):
    t = TS * np.arange(n)
    return 0.1 * (t > 0.01) + 0.05 * np.sin(2 * np.pi * 3.0 * t)


def assert_same_tf(ours, theirs):
    num, den = ours
    tn, td = np.squeeze(theirs.num[0][0]), np.squeeze(theirs.den[0][0])
    scale = den[0]
    np.testing.assert_allclose(den / scale, td / td[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(num / scale, tn / td[0], rtol=1e-9, atol=1e-9 * np.max(np.abs(tn / td[0])))


def check_step_response(dynamics, controller, ct_controller):
    r = reference_signal()
    got = step_objects_response(DrivePlant(dynamics, TS), controller, r)
    loop = ct.feedback(ct_controller * ct_plant(dynamics), 1)
    want = ct.forced_response(loop, T=TS * np.arange(len(r)), U=r).outputs
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.max(np.abs(want)))


@pytest.mark.parametrize("method", ["tustin", "euler"])
def test_loop_shaping_equals_python_control(dyn, method):
    args = (1.35, 4.2, 59.4, 5.94)
    ctrl = LoopShaping(*args, TS, discretization=method)
    assert_same_tf(ctrl.feedback_tf(), ct_loop_shaping(*args, method))
    check_step_response(dyn, ctrl, ct_loop_shaping(*args, method))


def test_loop_shaping_euler_is_eq_5_18():
    kc, alpha, wc, ki = 2.883, 4.0, 20.0, 2.0
    num, den = LoopShaping(kc, alpha, wc, ki, TS, discretization="euler").feedback_tf()
    lead_num = [alpha + TS * wc, -alpha]
    lead_den = [1 / alpha + TS * wc, -1 / alpha]
    pi_num, pi_den = [ki * TS + 1, -1], [1, -1]
    want_num = kc * np.polymul(lead_num, pi_num)
    want_den = np.polymul(lead_den, pi_den)
    np.testing.assert_allclose(num / den[0], want_num / want_den[0], rtol=1e-12)
    np.testing.assert_allclose(den / den[0], want_den / want_den[0], rtol=1e-12)


@pytest.mark.parametrize("method", ["tustin", "euler"])
def test_lead_lag_equals_python_control(dyn, method):
    args = (1.3, 17.8, 1.0 / (59.4 * math.sqrt(17.8)), 5.94)
    ctrl = LeadLag(*args, TS, discretization=method)
    assert_same_tf(ctrl.feedback_tf(), ct_lead_lag(*args, method))
    check_step_response(dyn, ctrl, ct_lead_lag(*args, method))


def test_loop_shaping_is_lead_lag_with_alpha_squared():
    ls = LoopShaping(1.5, 3.0, 40.0, 4.0, TS)
    ll = LeadLag(1.5, 9.0, 1.0 / (3.0 * 40.0), 4.0, TS)
    for a, b in zip(ls.feedback_tf(), ll.feedback_tf()):
        np.testing.assert_allclose(a, b, rtol=1e-13)


@pytest.mark.parametrize("method", ["tustin", "euler"])
def test_pid_equals_python_control(dyn, method):
    args = (0.8, 4.0, 0.012, 0.004)
    ctrl = PID(*args[:3], TS, derivative_filter=args[3], discretization=method)
    assert_same_tf(ctrl.feedback_tf(), ct_pid(*args, method))
    check_step_response(dyn, ctrl, ct_pid(*args, method))


@pytest.mark.parametrize("cancel", [False, True])
def test_pole_placement_places_the_poles(dyn, cancel):
    wn, zeta = 50.0, 0.9
    rst = design_rst(dyn, TS, wn, zeta, cancel_zeros=cancel)
    g = ct_plant(dyn)
    b = np.concatenate(([0.0], np.squeeze(g.num[0][0]) / np.squeeze(g.den[0][0])[0]))   # powers of z^-1
    a = np.squeeze(g.den[0][0]) / np.squeeze(g.den[0][0])[0]
    char = np.polyadd(np.polymul(a, rst.r), np.polymul(b, rst.s))
    poles = np.roots(char)
    sd = -zeta * wn + 1j * wn * math.sqrt(1 - zeta**2)
    designed = [np.exp(sd * TS), np.exp(np.conj(sd) * TS)]
    extra = -b[2] / b[1] if cancel else math.exp(-2 * wn * TS)       # cancelled zero / observer pole
    for p in designed + [extra]:
        assert np.min(np.abs(poles - p)) < 1e-9
    # the step objects run exactly that loop: x/x_r = T B / (A R + B S)
    n = max(len(char), len(b) + len(rst.t) - 1)
    loop = ct.tf(np.pad(np.polymul(b, rst.t), (0, n - len(b) - len(rst.t) + 1)), np.pad(char, (0, n - len(char))), TS)
    r = reference_signal()
    want = ct.forced_response(loop, T=TS * np.arange(len(r)), U=r).outputs
    got = step_objects_response(DrivePlant(dyn, TS), PolePlacement(rst.r, rst.s, rst.t, TS), r)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.max(np.abs(want)))
    assert complex(loop(1.0)).real == pytest.approx(1.0, rel=1e-9)   # Eq. 5.32: unit DC gain


def test_thesis_zero_cancellation_rings_the_effort(dyn):
    """Eq. 5.22 puts the ZOH zero (z ~ -1) into R: the effort alternates sign for a long time."""
    efforts = {}
    for cancel in (False, True):
        rst = design_rst(dyn, TS, 50.0, 0.9, cancel_zeros=cancel)
        ctrl, plant = PolePlacement(rst.r, rst.s, rst.t, TS), DrivePlant(dyn, TS, encoder_resolution=1e-3)
        meas, u = plant.reset(), []
        for k in range(600):
            u.append(ctrl.step((0.05 if k > 10 else 0.0, 0.0, 0.0), meas))
            meas = plant.step(u[-1])
        efforts[cancel] = np.array(u[300:])
    alternation = {c: np.mean(np.abs(np.diff(e))) for c, e in efforts.items()}
    assert alternation[True] > 10 * alternation[False]


def smc_for(dyn, lam=40.0, wo=30.0, d_min=-5.0, d_max=5.0):
    # m s^2 + K_s s + rho with a double root at -w_o
    return SlidingMode(dyn.m, dyn.c, lam, 2 * dyn.m * wo, dyn.m * wo * wo, d_min, d_max, TS)


def sine_reference(n, amplitude=5.0, hz=0.5):
    t = TS * np.arange(n)
    w = 2 * np.pi * hz
    return amplitude * np.sin(w * t), amplitude * w * np.cos(w * t), -amplitude * w * w * np.sin(w * t)


def run_smc(dyn, ctrl, disturbance, n=3000, resolution=0.0):
    plant = DrivePlant(dyn, TS, encoder_resolution=resolution)
    r, v, a = sine_reference(n)
    meas, err, est = plant.reset(r[0], v[0]), [], []
    for k in range(n):
        err.append(r[k] - plant.position)
        meas = plant.step(ctrl.step((r[k], v[k], a[k]), meas), disturbance)
        est.append(ctrl.disturbance_estimate)
    return np.array(err), np.array(est)


def test_sliding_mode_tracks_and_observer_converges(dyn):
    d = 0.3
    err, est = run_smc(dyn, smc_for(dyn), d)
    assert abs(est[-1] - d) < 2e-3 * d                  # Eq. 5.35 observer converged
    assert np.max(np.abs(err[-1000:])) < 1e-3           # mm, on a 5 mm, 0.5 Hz sine
    err0, _ = run_smc(dyn, smc_for(dyn), 0.0)
    assert np.max(np.abs(err[:500])) > 30 * np.max(np.abs(err0[:500]))   # the step disturbance bites...
    np.testing.assert_allclose(err[-1000:], err0[-1000:], rtol=0, atol=1e-9)   # ...and is fully absorbed
    # with a 1 um encoder the estimate is noisy but centred on d
    _, est_q = run_smc(dyn, smc_for(dyn), d, resolution=1e-3)
    assert abs(np.mean(est_q[-1000:]) - d) < 0.02 * d


def test_sliding_mode_observer_respects_bounds(dyn):
    _, est = run_smc(dyn, smc_for(dyn, d_min=-0.2, d_max=0.2), 0.3)
    assert est.max() < 0.2 + 1e-3                       # kappa = 0 at the bound (Eq. 5.36)
    assert est[-1] == pytest.approx(0.2, abs=1e-3)


@pytest.mark.parametrize("kind", ["pid", "lead_lag", "loop_shaping", "pole_placement", "sliding_mode"])
def test_analysis_model_is_the_step_law(dyn, kind):
    """closed_loop_tf (used for margins, poles, bandwidth) reproduces the per-step objects."""
    ctrl = {
        "pid": PID(0.8, 4.0, 0.012, TS),
        "lead_lag": LeadLag(1.3, 17.8, 0.001, 5.94, TS),
        "loop_shaping": LoopShaping(1.35, 4.2, 59.4, 5.94, TS),
        "pole_placement": PolePlacement(*(lambda d: (d.r, d.s, d.t))(design_rst(dyn, TS, 60.0, 0.8)), TS),
        "sliding_mode": smc_for(dyn, d_min=-1e3, d_max=1e3),
    }[kind]
    num, den = closed_loop_tf(dyn, TS, ctrl)
    r = reference_signal()
    want = ct.forced_response(ct.tf(num, den, TS), T=TS * np.arange(len(r)), U=r).outputs
    got = step_objects_response(DrivePlant(dyn, TS), ctrl, r)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-8 * np.max(np.abs(want)))


def test_feedforward_with_zoh_compensation_tracks_better(dyn):
    n = 2000
    r, v, a = sine_reference(n, 10.0, 2.0)
    errors = {}
    for comp in (False, True):
        ff = InversePlantFeedforward(dyn.m, dyn.c, TS, zoh_compensation=comp)
        ctrl = LoopShaping(1.35, 4.2, 59.4, 5.94, TS, feedforward=ff)
        res = simulate([DrivePlant(dyn, TS)], [ctrl], r[:, None], v[:, None], a[:, None])
        errors[comp] = np.max(np.abs(res.tracking_error[200:]))
    assert errors[True] < 0.2 * errors[False]


def test_anti_windup_limits_overshoot(dyn):
    overshoot = {}
    for aw in (True, False):
        ctrl = LoopShaping(1.35, 4.2, 59.4, 5.94, TS, anti_windup=aw)
        plant = DrivePlant(dyn, TS)
        meas, q, u = plant.reset(), [], []
        for _ in range(3000):
            u.append(ctrl.step((20.0, 0.0, 0.0), meas))
            meas = plant.step(u[-1])
            q.append(plant.position)
        assert np.max(np.abs(u)) <= 10.0
        assert ctrl.saturated is False                  # settled
        overshoot[aw] = max(q) - 20.0
    assert overshoot[True] < 0.5 * overshoot[False]


def test_rst_feedforward_uses_error_feedback(dyn):
    rst = design_rst(dyn, TS, 60.0, 0.9)
    ff = InversePlantFeedforward(dyn.m, dyn.c, TS)
    assert PolePlacement(rst.r, rst.s, rst.t, TS, feedforward=ff).error_feedback
    assert not PolePlacement(rst.r, rst.s, rst.t, TS).error_feedback


def test_parameter_errors_are_specific():
    with pytest.raises(InputError, match=r"loop_shaping: crossover"):
        LoopShaping(1.0, 4.0, -20.0, 2.0, TS)
    with pytest.raises(InputError, match=r"sliding_mode: disturbance bounds"):
        SlidingMode(0.01, 0.01, 10.0, 1.0, 0.01, 3.0, -3.0, TS)
    with pytest.raises(InputError, match=r"R must be monic"):
        PolePlacement([2.0, 0.5], [1.0, 0.2], [1.2], TS)
    with pytest.raises(InputError, match=r"discretization must be one of"):
        PID(1.0, 0.0, 0.0, TS, discretization="zoh")
    with pytest.raises(InputError, match=r"feedforward must be one of"):
        InversePlantFeedforward(0.01, 0.01, TS, mode="jerk")
