"""FK(IK(x)) = x and IK(FK(q)) = q, and FK against the thesis' homogeneous-transform chain."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.kinematics import TableTiltingAC, orientation_from_rotary

TOL = 1e-12


def random_poses(rng, n, tilt=(0.05, 2.1)):
    C = rng.uniform(-150.0, 150.0, (n, 3))
    a = rng.uniform(*tilt, n)
    c = rng.uniform(-np.pi, np.pi, n)
    O = np.column_stack([np.sin(a) * np.sin(c), np.sin(a) * np.cos(c), np.cos(a)])
    return C, O


def homogeneous(R=None, p=(0.0, 0.0, 0.0)):
    H = np.tile(np.eye(4), (np.shape(R)[0] if R is not None else 1, 1, 1))
    if R is not None:
        H[:, :3, :3] = R
    H[:, :3, 3] = p
    return H


def trot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    R = np.tile(np.eye(3), (angle.size, 1, 1))
    i, j = {"x": (1, 2), "z": (0, 1)}[axis]
    R[:, i, i], R[:, i, j], R[:, j, i], R[:, j, j] = c, -s, s, c
    return homogeneous(R)


def thesis_forward(Q, offsets):
    """Eq. 4.27-4.29 and 4.35 with 4x4 matrices: H_t^w = (H_w^b)^-1 H_t^b, tip = H_t^w [0 0 0 1]^T,
    orientation = H_t^w [0 0 1 0]^T."""
    n = Q.shape[0]
    zeros = np.zeros(n)
    T = lambda v: homogeneous(np.tile(np.eye(3), (n, 1, 1)), v)  # noqa: E731
    H_w_b = (T(np.column_stack([Q[:, 0], zeros, zeros])) @ T(np.column_stack([zeros, Q[:, 1], zeros]))
             @ T(offsets["L_Ty_a"]) @ trot("x", Q[:, 3]) @ T(offsets["L_a_c"]) @ trot("z", Q[:, 4])
             @ T(offsets["L_c_w"]))
    H_t_b = T(np.column_stack([zeros, zeros, Q[:, 2]])) @ T(offsets["L_Tz_t"])
    H_t_w = np.linalg.inv(H_w_b) @ H_t_b
    return H_t_w[:, :3, 3], H_t_w[:, :3, 2]


@pytest.mark.parametrize("branch", ["positive", "negative"])
def test_fk_of_ik_is_identity_on_random_poses(trt_offsets, branch):
    kin = TableTiltingAC(trt_offsets)
    C, O = random_poses(np.random.default_rng(7), 2000)
    ik = kin.inverse(C, O, branch=branch, path=False, check_strokes=False)
    assert np.all(np.sign(ik.axis("a")) == (1 if branch == "positive" else -1))
    tip, axis = kin.forward(ik.Q)
    assert np.abs(tip - C).max() < TOL  # mm
    assert np.abs(axis - O).max() < TOL


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_ik_of_fk_is_identity_on_random_axis_positions(trt_offsets, sign):
    kin = TableTiltingAC(trt_offsets)
    rng = np.random.default_rng(11)
    n = 2000
    Q = np.column_stack([rng.uniform(-300, 300, (n, 3)), sign * rng.uniform(0.05, 2.1, n),
                         rng.uniform(-np.pi, np.pi, n)])
    tip, axis = kin.forward(Q)
    ik = kin.inverse(tip, axis, branch="positive" if sign > 0 else "negative", path=False)
    assert np.abs(ik.Q - Q).max() < TOL  # mm and rad
    # 'auto' on independent poses picks the positive branch (A stroke is symmetric).
    auto = kin.inverse(tip, axis, path=False)
    assert np.all(auto.branch == 1)


def test_forward_matches_homogeneous_transform_chain(trt_offsets):
    kin = TableTiltingAC(trt_offsets)
    rng = np.random.default_rng(3)
    Q = np.column_stack([rng.uniform(-300, 300, (500, 3)), rng.uniform(-2.2, 2.2, 500), rng.uniform(-9, 9, 500)])
    offsets = {k: np.asarray(v) for k, v in trt_offsets.offsets.items()}
    tip_ref, axis_ref = thesis_forward(Q, offsets)
    tip, axis = kin.forward(Q)
    assert np.abs(tip - tip_ref).max() < TOL
    assert np.abs(axis - axis_ref).max() < 1e-14
    # FK's orientation is Eq. 4.32.
    assert np.abs(axis - orientation_from_rotary(Q[:, 3], Q[:, 4])).max() == 0.0


def test_path_round_trip_with_winding_c_axis(winding):
    """Smooth axis motion with C over several turns: IK(FK(q)) = q along the path, C unwrapped."""
    kin = TableTiltingAC(winding.machine)
    u = np.linspace(0.0, 1.0, 4001)
    Q = np.column_stack([100 * np.sin(3 * u), 80 * np.cos(2 * u), 50 * u, -0.3 - 1.5 * u ** 2, 14.0 * u - 2.0])
    tip, axis = kin.forward(Q)
    ik = kin.inverse(tip, axis, previous=Q[0])  # the machine stands at Q[0]: its branch, its turn of C
    assert np.all(ik.branch == -1) and ik.flips.size == 0
    assert np.abs(ik.Q[:, 3:] - Q[:, 3:]).max() < TOL
    assert np.abs(ik.Q[:, :3] - Q[:, :3]).max() < TOL
    assert ik.axis("c")[-1] == pytest.approx(12.0, abs=1e-12)  # two turns, no +-pi wraps
    # Without a previous position 'auto' starts on the positive branch, C in (-pi, pi], same poses.
    auto = kin.inverse(tip, axis)
    assert np.all(auto.branch == 1)
    assert -np.pi < auto.axis("c")[0] <= np.pi and np.abs(np.diff(auto.axis("c"))).max() < 0.01
    tip2, axis2 = kin.forward(auto.Q)
    assert np.abs(tip2 - tip).max() < TOL and np.abs(axis2 - axis).max() < 1e-14


def test_previous_picks_the_two_pi_multiple_and_the_branch(winding):
    kin = TableTiltingAC(winding.machine)
    C, O = winding.at(winding.u)
    first = kin.inverse(C, O)
    shifted = kin.inverse(C, O, previous=first.Q[0] + np.array([0, 0, 0, 0, 4 * np.pi]))
    assert np.abs(shifted.axis("c") - first.axis("c") - 4 * np.pi).max() < 1e-12
    other = kin.inverse(C, O, previous=np.array([0, 0, 0, -first.Q[0, 3], first.Q[0, 4] + np.pi]))
    assert np.all(other.branch == -first.branch)
    assert np.abs(other.axis("a") + first.axis("a")).max() < 1e-15
    tip, axis = kin.forward(other.Q)
    assert np.abs(tip - C).max() < TOL and np.abs(axis - O).max() < 1e-14


def test_single_pose_is_one_sample(trt):
    kin = TableTiltingAC(trt)
    ik = kin.inverse([10.0, 20.0, 30.0], [0.0, np.sin(0.3), np.cos(0.3)])
    assert ik.Q.shape == (1, 5)
    assert ik.Q[0] == pytest.approx([-10.0, -(20 * np.cos(0.3) - 30 * np.sin(0.3)),
                                     20 * np.sin(0.3) + 30 * np.cos(0.3), 0.3, 0.0], abs=1e-12)
