"""Table-tilting A/C kinematics on 1e5 samples of the Eq. 4.96 spiral: vectorized IK, IK + analytic
derivatives and FK, against peers measured in the same run:

* IK: a per-sample Python loop of the same closed form (Eq. 4.33, 4.42) with the math module;
* IK + derivatives: 11-point finite differences of the vectorized IK (33 IK calls), the
  obvious way to get Q', Q'', Q''' without the analytic chain;
* FK: the thesis' 4x4 homogeneous chain (Eq. 4.27-4.29) batched with numpy.linalg.inv.

Run: .venv/bin/python test/benchmarks/bench_kinematics.py [N]
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from nurbs_cnc.core.kinematics import kinematics_for, orientation_from_rotary, to_arc_length
from nurbs_cnc.core.machine import load_machine


def best_of(fn, repeat=5):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def spiral(u):
    """Tool tip and orientation with their u-derivatives (closed form of Eq. 4.96, O by Eq. 4.32)."""
    cu, su = np.cos(u), np.sin(u)
    C = np.stack([np.column_stack([15 * cu + 5 * su, 15 * su - 5 * cu, 15 * u]),
                  np.column_stack([-15 * su + 5 * cu, 15 * cu + 5 * su, np.full_like(u, 15.0)]),
                  np.column_stack([-15 * cu - 5 * su, -15 * su + 5 * cu, np.zeros_like(u)]),
                  np.column_stack([15 * su - 5 * cu, -15 * cu - 5 * su, np.zeros_like(u)])])
    A = -np.arccos(su / np.sqrt(5))
    Cr = -np.arctan(cu / np.sqrt(5))
    return C, orientation_from_rotary(A, Cr)


def loop_ik(C, O):
    out = np.empty((C.shape[0], 5))
    for k in range(C.shape[0]):
        x, y, z = C[k]
        oi, oj, ok = O[k]
        a = -math.acos(ok)
        c = math.atan2(oi, oj) + math.pi
        cc, sc, ca, sa = math.cos(c), math.sin(c), math.cos(a), math.sin(a)
        px, py = cc * x - sc * y, sc * x + cc * y
        out[k] = (-px, -(ca * py - sa * z), sa * py + ca * z, a, c)
    return out


def homogeneous_fk(Q):
    n = Q.shape[0]
    H = np.tile(np.eye(4), (n, 1, 1))
    ca, sa, cc, sc = np.cos(Q[:, 3]), np.sin(Q[:, 3]), np.cos(Q[:, 4]), np.sin(Q[:, 4])
    Rx = np.tile(np.eye(4), (n, 1, 1))
    Rx[:, 1, 1], Rx[:, 1, 2], Rx[:, 2, 1], Rx[:, 2, 2] = ca, -sa, sa, ca
    Rz = np.tile(np.eye(4), (n, 1, 1))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = cc, -sc, sc, cc
    H[:, 0, 3], H[:, 1, 3] = Q[:, 0], Q[:, 1]
    Ht = np.tile(np.eye(4), (n, 1, 1))
    Ht[:, 2, 3] = Q[:, 2]
    Htw = np.linalg.inv(H @ Rx @ Rz) @ Ht
    return Htw[:, :3, 3], Htw[:, :3, 2]


def main(n: int = 100_000) -> None:
    kin = kinematics_for(load_machine("five_axis_trt"))
    u = np.linspace(0.0, 4 * np.pi, n)
    Cd, Od_pos = spiral(u)
    # Orientation derivatives of the spiral by 11-point FD of the closed form (inputs only).
    h, nodes = 1e-3, np.arange(-5, 6)
    V = np.vander(nodes.astype(float), increasing=True).T
    W = [np.linalg.solve(V, np.eye(11)[k] * math.factorial(k)) for k in (1, 2, 3)]
    O_nodes = np.array([spiral(u + j * h)[1] for j in nodes])
    Od = np.stack([Od_pos] + [np.einsum("j,jni->ni", w, O_nodes) / h ** (k + 1) for k, w in enumerate(W)])
    Od[1] -= np.einsum("ni,ni->n", Od[0], Od[1])[:, None] * Od[0]  # keep O' tangent to rounding

    t_ik = best_of(lambda: kin.inverse(Cd[0], Od[0], branch="negative"))
    t_loop = best_of(lambda: loop_ik(Cd[0], Od[0]), repeat=1)
    res = kin.inverse(Cd[0], Od[0], branch="negative")
    check = loop_ik(Cd[0][:1000], Od[0][:1000]) - res.Q[:1000]
    check[:, 4] = np.angle(np.exp(1j * check[:, 4]))  # same C up to whole turns
    assert np.abs(check).max() < 1e-9

    t_der = best_of(lambda: kin.inverse_derivatives(Cd, Od, branch="negative"))
    t_s = best_of(lambda: to_arc_length(kin.inverse_derivatives(Cd, Od, branch="negative").derivatives, Cd))
    step = 0.01

    def fd_derivs():
        Q = np.array([kin.inverse(*(lambda c, o: (c[0], o))(*spiral(u + j * step)), branch="negative").Q
                      for j in nodes])
        return [np.einsum("j,jnq->nq", w, Q) / step ** (k + 1) for k, w in enumerate(W)]

    t_fd = best_of(fd_derivs, repeat=2)

    t_fk = best_of(lambda: kin.forward(res.Q))
    t_hfk = best_of(lambda: homogeneous_fk(res.Q))

    print(f"table-tilting A/C kinematics, N = {n} samples (spiral Eq. 4.96)")
    print(f"  IK positions            {t_ik * 1e3:8.2f} ms   per-sample math loop {t_loop * 1e3:9.1f} ms   "
          f"speed-up {t_loop / t_ik:6.1f}x")
    print(f"  IK + u-derivatives 1-3  {t_der * 1e3:8.2f} ms   11-point FD of IK    {t_fd * 1e3:9.1f} ms   "
          f"speed-up {t_fd / t_der:6.1f}x")
    print(f"  IK + derivatives in s   {t_s * 1e3:8.2f} ms   ({t_s / n * 1e9:.0f} ns per sample)")
    print(f"  FK                      {t_fk * 1e3:8.2f} ms   4x4 homogeneous+inv  {t_hfk * 1e3:9.1f} ms   "
          f"speed-up {t_hfk / t_fk:6.1f}x")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)
