"""Shared fixtures of the control tests: the thesis' machines and independent python-control
models of their drives (built from m, c only, never from nurbs_cnc's discretization)."""
from __future__ import annotations

import control as ct
import numpy as np
import pytest

from nurbs_cnc.core.machine import load_machine

TS = 1e-3
CT_METHOD = {"tustin": "tustin", "euler": "backward_diff"}   # the thesis' Euler is backward Euler


@pytest.fixture(scope="session")
def five_axis():
    return load_machine("five_axis_trt")


@pytest.fixture(scope="session")
def xy_table():
    return load_machine("xy_table")


@pytest.fixture(scope="session")
def lamb():
    return load_machine("lamb_xy")


def ct_plant(dynamics, ts=TS):
    """ZOH plant 1/(m s^2 + c s) from python-control."""
    return ct.c2d(ct.tf([1.0], [dynamics.m, dynamics.c, 0.0]), ts, "zoh")


def ct_bandwidth(sys, drop_db=-3.0):
    """-3 dB bandwidth [rad/s] of a discrete python-control system. control.bandwidth() evaluates
    discrete systems at s = j w instead of z = e^{j w Ts} (0.10.2), so bracket on its
    frequency_response and bisect on sys(z)."""
    ts = sys.dt
    dc = abs(complex(sys(1.0)))
    level = dc * 10.0 ** (drop_db / 20.0)
    w = np.geomspace(1e-2, 0.99 * np.pi / ts, 20000)
    mag = np.squeeze(ct.frequency_response(sys, w).magnitude)
    i = int(np.nonzero(mag < level)[0][0])
    lo, hi = w[i - 1], w[i]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if abs(complex(sys(np.exp(1j * mid * ts)))) < level:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def step_objects_response(plant, controller, reference, q0=0.0):
    """Run the per-step objects on a position reference (velocity/acceleration zero)."""
    controller.reset()
    meas = plant.reset(q0)
    out = np.empty(len(reference))
    for k, r in enumerate(reference):
        out[k] = plant.position
        meas = plant.step(controller.step((r, 0.0, 0.0), meas))
    return out


def ct_loop_shaping(kc, alpha, wc, ki, method):
    s = ct.tf("s")
    cs = kc * (s / (wc / alpha) + 1) / (s / (alpha * wc) + 1) * (1 + ki / s)     # Eq. 5.17
    return ct.c2d(cs, TS, CT_METHOD[method])


def ct_lead_lag(kc, alpha, tc, ki, method):
    s = ct.tf("s")
    return ct.c2d(kc * (1 + alpha * tc * s) / (1 + tc * s) * (ki + s) / s, TS, CT_METHOD[method])   # Eq. 5.11


def ct_pid(kp, ki, kd, tf, method):
    s = ct.tf("s")
    return ct.c2d(kp + ki / s + kd * s / (tf * s + 1), TS, CT_METHOD[method])       # Eq. 5.7, filtered D
