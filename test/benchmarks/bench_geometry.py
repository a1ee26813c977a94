"""Geometry benchmark: NurbsCurve evaluation vs geomdl, arc length vs scipy.integrate.quad.

Plain script (not collected by pytest): ``.venv/bin/python test/benchmarks/bench_geometry.py``.
Targets: evaluation >= 50x geomdl's throughput on 1e5 points; arc length of the extreme-knot
curve (Fig. 3.25) at eps 1e-12 in < 50 ms.
"""
from __future__ import annotations

import time

import numpy as np
from geomdl import NURBS
from scipy.integrate import quad

from nurbs_cnc.core.geometry import NurbsCurve, arc_length
from nurbs_cnc.examples.extreme_knot import curve as extreme_knot_curve

N_POINTS = 100_000


def best_of(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def random_curve(rng, n_ctrl=60, p=3, dim=3):
    U = np.concatenate([np.zeros(p + 1), np.sort(rng.uniform(0, 1, n_ctrl - p - 1)), np.ones(p + 1)])
    return NurbsCurve(rng.uniform(-100, 100, (n_ctrl, dim)), U, p, rng.uniform(0.5, 2.0, n_ctrl))


def geomdl_twin(curve):
    g = NURBS.Curve(normalize_kv=False)
    g.degree = curve.degree
    g.ctrlpts = curve.control_points.tolist()
    g.weights = curve.weights.tolist()
    g.knotvector = curve.knots.tolist()
    return g


def bench_evaluation():
    rng = np.random.default_rng(0)
    curve = random_curve(rng)
    g = geomdl_twin(curve)
    u = np.sort(rng.uniform(0, 1, N_POINTS))
    ours, pts = best_of(lambda: curve(u))
    t0 = time.perf_counter()
    ref = np.array(g.evaluate_list(u.tolist()))
    theirs = time.perf_counter() - t0
    err = np.abs(pts - ref).max()
    print(f"evaluation, rational cubic, {curve.n_control_points} control points, 3-D, {N_POINTS} points")
    print(f"  NurbsCurve: {ours * 1e3:8.2f} ms  {N_POINTS / ours:12.3e} points/s")
    print(f"  geomdl:     {theirs * 1e3:8.2f} ms  {N_POINTS / theirs:12.3e} points/s")
    print(f"  ratio (geomdl time / ours): {theirs / ours:.0f}x  (target >= 50x); max |diff| {err:.1e} mm")

    # Derivatives 0..3: geomdl on a 1/10 subset (pure Python), scaled to per-point rates.
    sub = u[:: 10]
    ours_d, _ = best_of(lambda: curve.derivatives(u, 3))
    t0 = time.perf_counter()
    for x in sub.tolist():
        g.derivatives(x, order=3)
    theirs_d = (time.perf_counter() - t0) * (u.size / sub.size)
    print(f"derivatives 0..3 on {N_POINTS} points (geomdl timed on {sub.size} and scaled)")
    print(f"  NurbsCurve: {ours_d * 1e3:8.2f} ms  {N_POINTS / ours_d:12.3e} points/s")
    print(f"  geomdl:     {theirs_d * 1e3:8.2f} ms  {N_POINTS / theirs_d:12.3e} points/s")
    print(f"  ratio: {theirs_d / ours_d:.0f}x")


def bench_arc_length():
    curve = extreme_knot_curve()
    eps = 1e-12
    ours, table = best_of(lambda: arc_length(curve, eps))
    breaks = curve.breakpoints()

    def speed(x):
        return float(np.linalg.norm(curve.derivatives(x, 1)[1]))

    calls = [0]

    def counted(x):
        calls[0] += 1
        return speed(x)

    def scipy_length():
        calls[0] = 0
        return quad(counted, breaks[0], breaks[-1], points=breaks[1:-1], epsabs=eps, epsrel=1e-14, limit=2000)[0]

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs, ref = best_of(scipy_length, repeat=2)
    print(f"arc length, extreme-knot curve (Fig. 3.25), eps {eps:g}")
    print(f"  adaptive Simpson 3/8 per knot span: {ours * 1e3:8.2f} ms  S = {table.length:.10f} mm  "
          f"({table.evaluations} evaluations, {table.u.size} table points)  target < 50 ms")
    print(f"  scipy.integrate.quad, knots as breakpoints: {theirs * 1e3:8.2f} ms  S = {ref:.10f} mm  "
          f"({calls[0]} evaluations)")
    print(f"  ratio (quad time / ours): {theirs / ours:.1f}x; |difference| {abs(table.length - ref):.1e} mm")
    for e in (1e-8, 1e-10):
        t, tab = best_of(lambda: arc_length(curve, e))
        print(f"  eps {e:g}: {t * 1e3:.2f} ms, {tab.evaluations} evaluations, S = {tab.length:.10f} mm")


if __name__ == "__main__":
    bench_evaluation()
    bench_arc_length()
