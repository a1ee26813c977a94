"""Drive plant: exact ZOH discretization, analytic responses, DAC, encoder and friction."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete, ss2tf

from nurbs_cnc.core.control import DriveDynamics, DrivePlant, drive_dynamics
from nurbs_cnc.core.errors import InputError

from .conftest import TS


def all_dynamics(machines):
    return [drive_dynamics(m, a) for m in machines for a in m.axis_names]


@pytest.fixture(scope="module")
def dynamics(five_axis, xy_table, lamb):
    return all_dynamics([five_axis, xy_table, lamb]) + [DriveDynamics(0.002, 0.0)]


def test_zoh_equals_scipy_cont2discrete(dynamics):
    for dyn in dynamics:
        a, b = dyn.state_space()
        ad, bd, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), TS, method="zoh")
        phi, gamma = dyn.discretize(TS)
        np.testing.assert_allclose(phi, ad, rtol=0, atol=1e-12)
        np.testing.assert_allclose(gamma, bd[:, 0], rtol=1e-12, atol=1e-18)


def test_transfer_function_is_eq_5_5(dynamics):
    for dyn in dynamics[:-1]:      # Eq. 5.5 needs c > 0
        k, tau = 1.0 / dyn.m, dyn.time_constant
        e = math.exp(-TS / tau)
        num = k * tau * np.array([TS + tau * e - tau, tau - TS * e - tau * e])
        den = np.array([1.0, -(1.0 + e), e])
        n, d = dyn.transfer_function(TS)
        np.testing.assert_allclose(d, den, rtol=1e-13)
        np.testing.assert_allclose(n, num, rtol=1e-6)   # Eq. 5.5 cancels ~7 digits itself
        a, b = dyn.state_space()
        ad, bd, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), TS, method="zoh")
        sn, sd = ss2tf(ad, bd, np.array([[1.0, 0.0]]), np.zeros((1, 1)))
        np.testing.assert_allclose(n, sn[0, 1:], rtol=1e-9)


def test_constant_effort_matches_analytic_solution(five_axis):
    dyn = drive_dynamics(five_axis, "x")
    plant = DrivePlant(dyn, TS)
    u, q0, v0 = 1.7, 3.0, -20.0
    plant.reset(q0, v0)
    n = 2000
    got = np.array([(plant.step(u), plant.position)[1] for _ in range(n)])
    t = TS * np.arange(1, n + 1)
    tau, v_inf = dyn.time_constant, u / dyn.c
    # m q'' + c q' = u: q = q0 + v_inf t + (v0 - v_inf) tau (1 - e^{-t/tau})
    want = q0 + v_inf * t + (v0 - v_inf) * tau * -np.expm1(-t / tau)
    np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-11)
    assert plant.velocity == pytest.approx(v_inf + (v0 - v_inf) * math.exp(-t[-1] / tau), rel=1e-11)


def test_undamped_drive_is_a_double_integrator():
    plant = DrivePlant(DriveDynamics(0.01, 0.0), TS)
    for _ in range(100):
        plant.step(2.0)
    t = 100 * TS
    assert plant.position == pytest.approx(0.5 * 200.0 * t * t, rel=1e-12)


def test_dac_saturates_and_disturbance_subtracts(five_axis):
    dyn = drive_dynamics(five_axis, "y")
    clipped, reference = DrivePlant(dyn, TS, dac_limit=10.0), DrivePlant(dyn, TS, dac_limit=10.0)
    for _ in range(50):
        clipped.step(-25.0)
        reference.step(-7.0, disturbance=3.0)     # -7 - 3 = -10 V net
    assert clipped.saturated and clipped.last_effort == -10.0
    assert not reference.saturated
    assert clipped.position == reference.position


def test_encoder_quantizes_and_velocity_is_backward_difference(five_axis):
    res = 1e-3
    plant = DrivePlant(drive_dynamics(five_axis, "x"), TS, encoder_resolution=res)
    prev = plant.reset(0.0004).position
    assert prev == 0.0
    for k in range(300):
        meas = plant.step(0.5 * math.sin(0.05 * k))
        counts = meas.position / res
        assert counts == pytest.approx(round(counts), abs=1e-9)
        assert abs(meas.position - plant.position) <= 0.5 * res + 1e-15
        assert meas.velocity == pytest.approx((meas.position - prev) / TS, rel=1e-12, abs=1e-9)
        prev = meas.position


def test_coulomb_friction_stops_exactly_where_the_ode_does(five_axis):
    dyn = drive_dynamics(five_axis, "x")
    fc, v0 = 0.05, 40.0
    plant = DrivePlant(dyn, TS, coulomb_friction=fc)
    plant.reset(0.0, v0)
    for _ in range(1000):           # stops after ~0.44 s
        plant.step(0.0)
    tau, vf = dyn.time_constant, fc / dyn.c
    t_stop = tau * math.log((v0 + vf) / vf)
    q_stop = tau * (v0 + vf) * -math.expm1(-t_stop / tau) - vf * t_stop
    assert plant.velocity == 0.0
    assert plant.position == pytest.approx(q_stop, rel=1e-12)
    # and it stays stuck while the drive is below the friction level
    for _ in range(100):
        plant.step(0.9 * fc)
    assert plant.position == pytest.approx(q_stop, rel=1e-12) and plant.velocity == 0.0


def test_coulomb_friction_against_solve_ivp(five_axis):
    dyn = drive_dynamics(five_axis, "a")
    fc, u = 0.004, 0.02
    plant = DrivePlant(dyn, TS, coulomb_friction=fc)
    n = 300
    for _ in range(n):
        plant.step(u)
    sol = solve_ivp(lambda t, x: [x[1], (u - fc - dyn.c * x[1]) / dyn.m], (0.0, n * TS), [0.0, 0.0],
                    rtol=1e-12, atol=1e-14)
    assert plant.position == pytest.approx(sol.y[0, -1], rel=1e-9)
    assert plant.velocity == pytest.approx(sol.y[1, -1], rel=1e-9)


def test_bad_input_is_named(five_axis):
    plant = DrivePlant(drive_dynamics(five_axis, "c"), TS, name="c")
    plant.step(1.0)
    with pytest.raises(InputError, match=r"axis 'c'.*step 1.*finite"):
        plant.step(float("nan"))
    assert plant.steps == 1                     # nothing lost: the state did not move
    with pytest.raises(InputError, match="inertia"):
        DriveDynamics(-1.0, 0.1)
    with pytest.raises(InputError, match="unit"):
        DriveDynamics(1.0, 0.1, unit="inch")
    with pytest.raises(InputError, match="encoder resolution"):
        DrivePlant(DriveDynamics(1.0, 0.1), TS, encoder_resolution=-1e-3)


def test_linear_motor_normalization_table_4_3(xy_table):
    x = drive_dynamics(xy_table, "x")
    gain = 0.28568 * 99.5447 * 1000.0
    assert x.m == pytest.approx(5.447 / gain, rel=1e-15)
    assert x.c == pytest.approx(18.0928 / gain, rel=1e-15)
