"""The A = 0 pole (tool axis parallel to C): flags, held C, branch switches, finite derivatives."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.kinematics import IKStatus, TableTiltingAC


def crossing_jets(oracle, t):
    """A curved tool-axis path through the pole at t = 0 (so C' is not zero there)."""
    T = oracle.Jet.variable(t)
    TA = [T + 0.3 * T * T, 0.5 * T - 0.4 * T * T * T, oracle.Jet.const(1.0, T)]
    norm = oracle.sqrt(TA[0] * TA[0] + TA[1] * TA[1] + TA[2] * TA[2])
    tip = [20 * oracle.cos(T), 10 * oracle.sin(T), 5 * T]
    return oracle.vec_derivs(tip), oracle.vec_derivs([x / norm for x in TA])


@pytest.fixture(scope="module")
def kin(trt):
    return TableTiltingAC(trt)


def test_path_through_the_pole_is_flagged_finite_and_continuous(kin, oracle):
    t = np.arange(-10, 11) * 0.05  # t[10] == 0.0 exactly: O = [0, 0, 1]
    Cd, Od = crossing_jets(oracle, t)
    res = kin.inverse_derivatives(Cd, Od)
    assert res.status is IKStatus.SINGULAR
    assert np.flatnonzero(res.singular).tolist() == [10]
    assert np.all(np.isfinite(res.derivatives))
    a, c = res.axis("a"), res.axis("c")
    assert a[10] == 0.0 and c[10] == c[9]  # C held at the last defined value
    # 'auto' switches branch after the pole: A changes sign, C does not make a half turn.
    assert res.flips.tolist() == [11] and res.branch[0] == 1 and res.branch[-1] == -1
    assert np.all(np.diff(a) < 0)
    assert np.abs(np.diff(c)).max() < 0.02
    # FK reproduces every pose, the flagged one included (its C is arbitrary, A = 0).
    tip, axis = kin.forward(res.Q)
    assert np.abs(axis - Od[0]).max() < 1e-15 and np.abs(tip - Cd[0]).max() < 1e-12


def test_forced_branch_through_the_pole_makes_the_half_turn(kin, oracle):
    t = np.arange(-10, 11) * 0.05
    Cd, Od = crossing_jets(oracle, t)
    res = kin.inverse(Cd[0], Od[0], branch="positive")
    assert np.all(res.axis("a") >= 0) and res.flips.size == 0
    jump = np.diff(res.axis("c"))[10]
    assert abs(abs(jump) - np.pi) < 0.05  # the price of forcing A >= 0 through the pole


@pytest.mark.parametrize("h", [0.05, 0.005])
def test_pole_derivatives_approach_the_smooth_solution(kin, oracle, h):
    """At the flagged sample the derivatives are evaluated at the held C (one step behind the pole's
    limit direction), so they match the smooth path's to O(h): compare with FD of the smooth IK
    solution on nodes that skip the pole."""
    t = np.arange(-10, 11) * h
    res = kin.inverse_derivatives(*crossing_jets(oracle, t))
    nodes = np.array([-5, -4, -3, -2, -1, 1, 2, 3, 4, 5])
    step = 0.002
    Cd, Od = crossing_jets(oracle, nodes * step)
    smooth = kin.inverse(Cd[0], Od[0]).Q[:, 3:]
    for k in (1, 2):
        fd = oracle.fd_weights(nodes, k) @ smooth / step ** k
        err = np.abs(res.derivatives[k, 10, 3:] - fd) / np.abs(fd).max()
        assert err.max() < 0.4 * h, (k, err)
    assert res.derivatives[3, 10, 4] == 0.0  # C''' needs O'''' at the pole: returned as 0


def test_path_starting_on_the_pole_takes_the_next_c(kin):
    t = np.linspace(0.0, 0.5, 11)
    O = np.column_stack([0.6 * t, 0.8 * t, np.ones_like(t)])
    O /= np.linalg.norm(O, axis=1)[:, None]
    C = np.column_stack([t, t, t])
    res = kin.inverse(C, O)
    assert res.singular.tolist() == [True] + [False] * 10
    assert res.axis("c")[0] == res.axis("c")[1] == pytest.approx(np.arctan2(0.6, 0.8))
    held = kin.inverse(C, O, previous=[0, 0, 0, 0.0, 7.0])  # parked elsewhere: C held there first
    assert held.axis("c")[0] == 7.0
    assert held.axis("c")[1] == pytest.approx(np.arctan2(0.6, 0.8) + 2 * np.pi)


def test_three_axis_path_on_the_five_axis_machine(kin):
    """Tool axis parallel to C on every sample: all flagged, C held (0 or previous), rates zero."""
    n = 9
    Cd = np.zeros((4, n, 3))
    Cd[0] = np.column_stack([np.linspace(0, 80, n), np.zeros(n), np.zeros(n)])
    Cd[1, :, 0] = 80.0
    Od = np.zeros((4, n, 3))
    Od[0, :, 2] = 1.0
    res = kin.inverse_derivatives(Cd, Od)
    assert res.singular.all() and np.all(res.axis("c") == 0.0) and np.all(res.axis("a") == 0.0)
    assert np.all(res.derivatives[1:, :, 3:] == 0.0)
    assert np.allclose(res.derivatives[1, :, :3], [-80.0, 0.0, 0.0])
    assert np.all(kin.inverse(Cd[0], Od[0], previous=[0, 0, 0, 0, 1.25]).axis("c") == 1.25)


@pytest.mark.parametrize("miss, flips", [(1e-4, 1), (0.05, 0)])
def test_grazing_the_pole(kin, miss, flips):
    """Passing the pole closer than the sample spacing, 'auto' switches branch (small joint step);
    farther away it stays and C turns through ~pi over several samples, continuously."""
    t = (np.arange(100) - 49.5) * 0.01  # step 0.01, no sample at t = 0
    O = np.column_stack([t, np.full_like(t, miss), np.ones_like(t)])
    O /= np.linalg.norm(O, axis=1)[:, None]
    res = kin.inverse(np.zeros_like(O), O)
    assert res.flips.size == flips and not res.singular.any()
    steps = np.hypot(np.diff(res.axis("a")), np.diff(res.axis("c")))
    assert steps.max() < (0.05 if flips else 0.5)
    tip, axis = kin.forward(res.Q)
    assert np.abs(axis - O).max() < 1e-15


@pytest.mark.parametrize("branch", ["auto", "positive", "negative"])
def test_pole_c_is_the_held_value_on_every_branch(kin, branch):
    O = np.tile([0.0, 0.0, 1.0], (4, 1))
    C = np.zeros((4, 3))
    assert np.all(kin.inverse(C, O, branch=branch).axis("c") == 0.0)
    assert np.all(kin.inverse(C, O, branch=branch, previous=[0, 0, 0, 0, -4.0]).axis("c") == -4.0)
    assert np.all(kin.inverse(C, O, branch=branch, path=False).axis("c") == 0.0)
