"""Controller comparison on the LAMB ball-screw X-Y table (thesis Sec. 5.4, Tables 5.2-5.4).

Path: a cubic NurbsCurve (nurbs_cnc.core.geometry) with two reversals of x and two tight
"wheels", scaled to the thesis' 318.329 mm, run with a trapezoidal feed; u(s) from the
geometry core's adaptive arc-length table (eps 1e-10) with exact du/ds = 1/|C'(u)| (cubic
Hermite), axis velocity/acceleration by the chain rule. For each controller: max tracking error
per axis, max contour error (Eq. 4.95) and the exact distance to the path, residual error at
rest, peak effort; once without friction and once with an assumed Coulomb friction.

Per-step cost [us] of each controller and of the plant, against peers measured in the same run:
* per-step peer: scipy.signal.lfilter called once per sample with its zi state (the same
  recursion a scipy user would write for a message-driven servo);
* batch peer: python-control forced_response of the equivalent linear closed loop over the
  whole reference (no per-step interface); the max relative difference of the two is printed.

Run: .venv/bin/python test/benchmarks/bench_controllers.py [feed_mm_s] [accel_mm_s2]
"""
from __future__ import annotations

import sys
import time

import control as ct
import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.signal import lfilter

from nurbs_cnc.core.control import (DrivePlant, build_axes, closed_loop_tf, contour_error, path_distance,
                                    simulate)
from nurbs_cnc.core.geometry import NurbsCurve, arc_length
from nurbs_cnc.core.machine import load_machine

TEST_PATH_LENGTH = 318.329   # mm, Sec. 5.4.2
THESIS_CONTOUR = {"loop_shaping": 0.892, "pole_placement": 0.269, "sliding_mode": 0.334}
FRICTION_V = 0.2             # a second run with this Coulomb friction on both axes


def test_path() -> NurbsCurve:
    cp = np.array([[0, 0], [40, 0], [80, 10], [100, 40], [80, 60], [60, 40], [80, 20], [120, 30],
                   [150, 60], [130, 90], [100, 80], [110, 55], [150, 50], [190, 70], [200, 100]], float)
    n, p = len(cp), 3
    knots = np.concatenate([np.zeros(p), np.linspace(0, 1, n - p + 1), np.ones(p)])
    raw = NurbsCurve(cp, knots, p)
    scale = TEST_PATH_LENGTH / arc_length(raw, 1e-10).length
    return NurbsCurve(cp * scale + np.array([150.0, 100.0]), knots, p)


def trapezoid(length, feed, accel, ts, dwell=0.5):
    """s(t), s'(t), s''(t) of a rest-to-rest trapezoidal feed plus a dwell at the end."""
    t_acc = feed / accel
    if accel * t_acc * t_acc > length:            # triangular
        t_acc = np.sqrt(length / accel)
        feed = accel * t_acc
    t_flat = (length - accel * t_acc * t_acc) / feed
    t_end = 2 * t_acc + t_flat
    t = np.arange(int(np.ceil((t_end + dwell) / ts)) + 1) * ts
    s = np.where(t < t_acc, 0.5 * accel * t * t,
                 np.where(t < t_acc + t_flat, 0.5 * accel * t_acc**2 + feed * (t - t_acc),
                          length - 0.5 * accel * np.clip(t_end - t, 0, None) ** 2))
    sd = np.where(t < t_acc, accel * t, np.where(t < t_acc + t_flat, feed, accel * np.clip(t_end - t, 0, None)))
    sdd = np.where(t < t_acc, accel, np.where(t < t_acc + t_flat, 0.0, np.where(t < t_end, -accel, 0.0)))
    return t, np.minimum(s, length), sd, sdd


def axis_reference(curve, table, s, sd, sdd):
    speed = np.linalg.norm(curve.derivatives(table.u, 1)[1], axis=1)
    u_of_s = CubicHermiteSpline(table.s, table.u, 1.0 / speed)
    u = np.clip(u_of_s(s), *curve.domain)
    d = curve.derivatives(u, 2)
    c1, c2 = d[1], d[2]
    n2 = np.einsum("ij,ij->i", c1, c1)
    du = 1.0 / np.sqrt(n2)                                    # du/ds
    ddu = -np.einsum("ij,ij->i", c1, c2) / (n2 * n2)          # d2u/ds2
    ud, udd = du * sd, ddu * sd * sd + du * sdd
    return d[0], c1 * ud[:, None], c2 * (ud * ud)[:, None] + c1 * udd[:, None]


def per_step_us(fn, n, repeat=5):
    best = np.inf
    for _ in range(repeat):          # best of: the 2 cores are shared
        start = time.perf_counter()
        fn(n)
        best = min(best, time.perf_counter() - start)
    return 1e6 * best / n


def comparison(machine, pos, vel, acc, dense, friction):
    header = (f"{'controller':<16}{'feedforward':<24}{'max|e_x| mm':>12}{'max|e_y| mm':>12}{'max|eps_c|':>11}"
              f"{'max dist':>10}{'final |e|':>11}{'max|u| V':>9}  status   thesis eps_c")
    print(header)
    print("-" * len(header))
    runs = [("loop_shaping", None), ("loop_shaping", "none"), ("pole_placement", None),
            ("pole_placement", "none"), ("sliding_mode", None)]
    for kind, ff in runs:
        spec = {"type": kind} if ff is None else {"type": kind, "feedforward": ff}
        axes = build_axes(machine, spec, coulomb_friction=friction)
        res = simulate({k: a.plant for k, a in axes.items()}, {k: a.controller for k, a in axes.items()},
                       pos, vel, acc)
        eps = contour_error(pos, res.positions, tangent=vel)
        dist = path_distance(dense, res.positions)
        e = res.max_tracking_error
        ff_name = {"velocity_acceleration": "vel+acc"}.get(axes["x"].controller.feedforward_mode, "none")
        ff_name += " (machine file)" if ff is None else ""
        print(f"{kind:<16}{ff_name:<24}{e[0]:>12.4f}{e[1]:>12.4f}{np.abs(eps).max():>11.4f}{dist.max():>10.4f}"
              f"{np.hypot(*res.tracking_error[-1]):>11.5f}{np.abs(res.efforts).max():>9.2f}  {res.status:<8} "
              f"{THESIS_CONTOUR[kind]}")


def main(feed=40.0, accel=200.0):
    machine = load_machine("lamb_xy")
    ts = machine.sample_time
    curve = test_path()
    table = arc_length(curve, 1e-10)
    t, s, sd, sdd = trapezoid(table.length, feed, accel, ts)
    pos, vel, acc = axis_reference(curve, table, s, sd, sdd)
    dense = curve(np.linspace(*curve.domain, 200001))
    # extend both ends along the tangent: lag along the path at start/stop is not a contour error
    ends = curve.derivatives(np.array(curve.domain), 1)
    tangents = ends[1] / np.linalg.norm(ends[1], axis=1)[:, None]
    dense = np.vstack([dense[0] - 5.0 * tangents[0], dense, dense[-1] + 5.0 * tangents[1]])
    print(f"LAMB X-Y table, NurbsCurve test path {table.length:.3f} mm (thesis {TEST_PATH_LENGTH}), "
          f"trapezoidal feed {feed} mm/s, {accel} mm/s^2, {t[-1]:.2f} s, Ts = {ts} s, 1 um encoders")
    print(f"path spans x [{pos[:, 0].min():.1f}, {pos[:, 0].max():.1f}] y [{pos[:, 1].min():.1f}, {pos[:, 1].max():.1f}] mm;"
          f" peak axis |a| {np.abs(acc).max(axis=0).round(1)} mm/s^2")
    for friction in (0.0, FRICTION_V):
        print(f"Coulomb friction {friction} V" + ("" if friction == 0.0 else " (assumed; the thesis does not identify it)"))
        comparison(machine, pos, vel, acc, dense, friction)
        print()

    # -- per-step cost -------------------------------------------------------------------------
    n = 20000
    rng = np.random.default_rng(0)
    refs = [(float(r), 0.0, 0.0) for r in rng.normal(0, 0.01, n)]
    print(f"{'per-step cost (us), ' + str(n) + ' steps':<44}{'ours':>8}{'lfilter+zi':>12}{'ratio':>8}")
    axes_by_kind = {k: build_axes(machine, k) for k in ("loop_shaping", "pole_placement", "sliding_mode")}
    axes_by_kind["loop_shaping (no ff)"] = build_axes(machine, {"type": "loop_shaping", "feedforward": "none"})
    for name, axes in axes_by_kind.items():
        ctrl, plant = axes["x"].controller, axes["x"].plant
        meas = plant.measure()

        def ours(count, ctrl=ctrl, meas=meas):
            for k in range(count):
                ctrl.step(refs[k], meas)

        num, den = ctrl.feedback_tf()
        zi = np.zeros(max(len(num), len(den)) - 1)

        def peer(count, num=num, den=den, zi=zi):
            z = zi.copy()
            for k in range(count):
                _, z = lfilter(num, den, [refs[k][0]], zi=z)

        ctrl.reset()
        a, b = per_step_us(ours, n), per_step_us(peer, n)
        print(f"  {name:<42}{a:>8.2f}{b:>12.2f}{b / a:>8.1f}x")
    plant = DrivePlant(axes_by_kind["loop_shaping"]["x"].plant.dynamics, ts, encoder_resolution=1e-3)
    efforts = rng.normal(0, 1, n).tolist()

    def plant_ours(count):
        for k in range(count):
            plant.step(efforts[k])

    gn, gd = plant.dynamics.transfer_function(ts)

    def plant_peer(count):
        z = np.zeros(2)
        for k in range(count):
            _, z = lfilter(np.concatenate(([0.0], gn)), gd, [efforts[k]], zi=z)

    a, b = per_step_us(plant_ours, n), per_step_us(plant_peer, n)
    print(f"  {'plant (ZOH, DAC, encoder)':<42}{a:>8.2f}{b:>12.2f}{b / a:>8.1f}x")
    print()

    # -- batch: simulate() vs python-control forced_response on the linear loop ------------------
    print("whole-path closed loop, no quantization/feedforward: simulate() vs python-control forced_response")
    for kind in ("loop_shaping", "pole_placement", "sliding_mode"):
        spec = {"type": kind, "feedforward": "none"} if kind != "sliding_mode" else {"type": kind}
        axes = build_axes(machine, spec, quantize=False)
        ax = axes["x"]
        x = pos[:, :1] - pos[0, 0]      # motion from rest at 0, so the linear model applies
        zero = np.zeros_like(x)         # the linear model covers the position path only
        start = time.perf_counter()
        res = simulate([ax.plant], [ax.controller], x, zero, zero, start_at_reference=False)
        ours = time.perf_counter() - start
        num, den = closed_loop_tf(ax.plant.dynamics, ts, ax.controller)
        sys_cl = ct.tf(num, den, ts)
        start = time.perf_counter()
        want = ct.forced_response(sys_cl, T=t, U=x[:, 0]).outputs
        peer = time.perf_counter() - start
        diff = np.max(np.abs(res.positions[:, 0] - want)) / np.max(np.abs(want))
        assert res.status == "ok"
        print(f"  {kind:<16} ours {1e3 * ours:8.1f} ms ({1e6 * ours / len(t):.2f} us/step)   "
              f"forced_response {1e3 * peer:7.1f} ms   ratio {ours / peer:6.1f}x   max rel. difference {diff:.1e}")


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:3]]
    main(*args)
