"""The 5-axis spiral of Eq. 4.96 (seed_cases.yaml: spiral_5axis_toolpath), u in [0, 4 pi]."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.kinematics import IKStatus, kinematics_for, orientation_from_rotary, parameter_rates


def printed_spiral(u):
    C = np.column_stack([15 * np.cos(u) + 5 * np.sin(u), 15 * np.sin(u) - 5 * np.cos(u), 15 * u])
    A = -np.arccos(np.sin(u) / np.sqrt(5))
    Cr = -np.arctan(np.cos(u) / np.sqrt(5))
    return C, A, Cr


@pytest.fixture(scope="module")
def solved(trt):
    u = np.linspace(0.0, 4.0 * np.pi, 2001)
    C, A, Cr = printed_spiral(u)
    O = orientation_from_rotary(A, Cr)  # Eq. 4.32 with the printed A(u), C(u)
    return u, C, A, Cr, O, kinematics_for(trt)


def test_negative_branch_recovers_printed_rotary_positions(solved):
    u, C, A, Cr, O, kin = solved
    ik = kin.inverse(C, O, branch="negative")
    assert ik.status is IKStatus.OK and ik.flips.size == 0
    assert np.abs(ik.axis("a") - A).max() < 1e-12
    assert np.abs(ik.axis("c") - Cr).max() < 1e-12
    # FK of the recovered axes returns the printed tool tip and orientation.
    tip, axis = kin.forward(ik.Q)
    assert np.abs(tip - C).max() < 1e-12 and np.abs(axis - O).max() < 1e-15


def test_c_is_continuous_and_auto_with_a_negative_start_follows_the_thesis(solved):
    u, C, A, Cr, O, kin = solved
    ik = kin.inverse(C, O, previous=[0.0, 0.0, 0.0, -1.5, 0.0])  # machine parked on the A < 0 side
    assert np.all(ik.branch == -1)
    assert np.abs(ik.axis("a") - A).max() < 1e-12
    step = np.abs(np.diff(ik.axis("c")))
    # |dC/du| <= 1/sqrt(5) on this path, so a step above that bound times du would be a jump.
    assert step.max() <= (1 / np.sqrt(5)) * (u[1] - u[0]) * 1.0001
    # Positive branch: the same poses with A -> -A, C -> C + pi (unwrapped, so continuous too).
    pos = kin.inverse(C, O, branch="positive")
    assert np.abs(pos.axis("a") + A).max() < 1e-12
    assert np.abs(pos.axis("c") - pos.axis("c")[0] - (Cr - Cr[0])).max() < 1e-12
    assert np.abs(np.mod(pos.axis("c")[0] - Cr[0], 2 * np.pi) - np.pi) < 1e-12


def test_spiral_axis_ranges_and_length(solved):
    """Zero offsets: |Q_xyz| = |C| (a rotation and sign flips); the printed A stays in (-pi, 0) inside the
    stroke; the tool tip speed is sqrt(475) mm/rad, so two turns are 273.878 mm (seed length_note)."""
    u, C, A, Cr, O, kin = solved
    ik = kin.inverse(C, O, branch="negative")
    assert np.allclose(np.linalg.norm(ik.Q[:, :3], axis=1), np.linalg.norm(C, axis=1), rtol=0, atol=1e-12)
    a = ik.axis("a")
    assert -np.arccos(-1 / np.sqrt(5)) - 1e-12 <= a.min() and a.max() <= -np.arccos(1 / np.sqrt(5)) + 1e-12
    C1 = np.column_stack([-15 * np.sin(u) + 5 * np.cos(u), 15 * np.cos(u) + 5 * np.sin(u), np.full_like(u, 15.0)])
    C2 = np.column_stack([-C[:, 0], -C[:, 1], np.zeros_like(u)])
    C3 = np.column_stack([-C1[:, 0], -C1[:, 1], np.zeros_like(u)])
    rates = parameter_rates(np.stack([C, C1, C2, C3]))
    assert np.allclose(rates[0], 1 / np.sqrt(475), rtol=1e-15)
    assert np.abs(rates[1]).max() < 1e-17  # constant speed: C'.C'' = 0
    assert 4 * np.pi / rates[0].mean() == pytest.approx(273.878, abs=5e-4)
