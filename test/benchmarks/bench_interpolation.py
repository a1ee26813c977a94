"""Interpolation benchmark (thesis Sec. 4.7, Table 4.1 'Computation Time').

On the fitter's fan (``nurbs_cnc.examples.fan_toolpath``: quintic, 55 control points, 602 mm) along
the Table 4.1 profile (50 mm/s, A = 4905, J = 5e4, Ts = 1 ms), in one run:

* per-step cost of every method's stepper (the 1 kHz interpolator node's call), us;
* vectorized cost of natural and fcp over 1e6 sorted displacements, samples/s;
* the ratio taylor2 / fcp per step (thesis on dSPACE: 7.116 / 0.0202 ms = 352x);
* peers measured in the same run: scipy.interpolate.PPoly holding the same segments (vectorized and
  one call per step), and the NURBS derivative call a Taylor step cannot avoid;
* FCP fit time per eps_MSE (pre-processing) and the exact arc-length inverse (offline reference).

Targets: fcp per step <= 5 us; fcp vectorized >= 1e7 samples/s.
Run: .venv/bin/python test/benchmarks/bench_interpolation.py
"""
from __future__ import annotations

import time

import numpy as np
from scipy.interpolate import PPoly

from nurbs_cnc.core.feed.constraints import ConstraintCurve
from nurbs_cnc.core.feed.planner import FeedScheduler
from nurbs_cnc.core.interpolation import Interpolator, arc_length_inverse, fit_feed_correction

THESIS_MS = {"natural": 0.0128, "taylor1": 6.786, "taylor2": 7.116, "fcp": 0.0202}   # Table 4.1, dSPACE
TARGET_STEP_US = 5.0
TARGET_RATE = 1e7


def best_of(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        times.append(time.perf_counter() - started)
    return min(times)


def per_step(stepper, values) -> float:
    def run():
        stepper.reset()
        step = stepper.step
        for x in values:
            step(x)
    return best_of(run, 3) / len(values)


def ppoly_of(fcp) -> PPoly:
    """The same segments as a scipy PPoly in the local variable s - s_0^j (coefficients a_k / dS^(7-k))."""
    dS = np.diff(fcp.s_breaks)
    powers = np.arange(7, -1, -1)
    c = (fcp.coefficients / dS[:, None] ** powers[None, :]).T
    return PPoly(c, fcp.s_breaks, extrapolate=False)


def main() -> None:
    from nurbs_cnc.examples import fan_toolpath

    document = fan_toolpath.document()
    spline, table = document.spline(), document.arc_length
    S = table.length
    plan = FeedScheduler().plan(ConstraintCurve.from_feed([0.0, S], [50.0, 50.0], 4905.0, 5e4))
    _, s = plan.profile.sample(1e-3)
    values = s.tolist()
    print(f"fan_toolpath: {spline.tool_tip.n_control_points} control points, degree {spline.degree}, S = {S:.3f} mm, "
          f"{s.size} samples of 1 ms")

    fits = {}
    for eps in (1e-8, 1e-10, 1e-12):
        started = time.perf_counter()
        fits[eps] = fit_feed_correction(spline.tool_tip, table, eps)
        print(f"  fcp fit eps_MSE {eps:g}: {fits[eps].n_segments} segments in {time.perf_counter() - started:.3f} s")
    fcp = fits[1e-12]

    print("\nper step (stepper.step, plain Python, this machine) vs Table 4.1 (dSPACE):")
    steps = {}
    for method in ("natural", "taylor1", "taylor2", "taylor-knots", "fcp"):
        interpolator = Interpolator(spline, table, method, fcp=fcp if method == "fcp" else None)
        steps[method] = per_step(interpolator.stepper(), values)
        thesis = THESIS_MS.get(method)
        print(f"  {method:<13} {1e6 * steps[method]:9.3f} us" + (f"   thesis {1e3 * thesis:8.1f} us" if thesis else ""))
    curve = spline.tool_tip
    u_values = fcp(s[:2000]).tolist()
    derivative_call = best_of(lambda: [curve.derivatives(x, 2) for x in u_values], 3) / 2000
    pp = ppoly_of(fcp)
    ppoly_step = best_of(lambda: [pp(x) for x in values[:2000]], 3) / 2000
    print(f"  peer: NurbsCurve.derivatives(u, 2) alone {1e6 * derivative_call:.3f} us; scipy PPoly(s) per call "
          f"{1e6 * ppoly_step:.3f} us")
    print(f"  ratio taylor2 / fcp per step: {steps['taylor2'] / steps['fcp']:.0f}x (thesis 352x); "
          f"PPoly call / fcp step: {ppoly_step / steps['fcp']:.1f}x")
    verdict = "meets" if 1e6 * steps["fcp"] <= TARGET_STEP_US else "MISSES"
    print(f"  fcp per step {1e6 * steps['fcp']:.3f} us: {verdict} the {TARGET_STEP_US:g} us target")

    print("\nvectorized, 1e6 sorted displacements:")
    dense = np.linspace(0.0, S, 1_000_000)
    natural = Interpolator(spline, table, "natural")
    t_fcp = best_of(lambda: fcp(dense))
    t_nat = best_of(lambda: natural.parameters(dense))
    t_pp = best_of(lambda: pp(dense))
    agree = float(np.abs(pp(dense[1:-1]) - fcp(dense[1:-1])).max())
    print(f"  fcp      {dense.size / t_fcp:.3g} samples/s ({1e9 * t_fcp / dense.size:.1f} ns/sample)")
    print(f"  natural  {dense.size / t_nat:.3g} samples/s")
    print(f"  peer scipy PPoly, same segments: {dense.size / t_pp:.3g} samples/s; fcp / PPoly speed "
          f"{t_pp / t_fcp:.2f}x; max |difference| {agree:.2e}")
    shuffled = np.random.default_rng(0).permutation(dense)
    print(f"  fcp on unsorted displacements: {dense.size / best_of(lambda: fcp(shuffled)):.3g} samples/s")
    verdict = "meets" if dense.size / t_fcp >= TARGET_RATE else "MISSES"
    print(f"  fcp vectorized: {verdict} the {TARGET_RATE:.0e} samples/s target")

    from nurbs_cnc.examples import spiral_toolpath
    from nurbs_cnc.io.toolpath_document import attach_feed_correction
    from nurbs_cnc.pipeline.program import interpolator_of

    five_axis = interpolator_of(attach_feed_correction(spiral_toolpath.document(), 1e-12), "fcp")
    stepper = five_axis.stepper()
    grid = np.linspace(0.0, five_axis.length, 2000).tolist()
    tick = best_of(lambda: [five_axis.pose(stepper.step(x)) for x in grid], 3) / len(grid)
    print(f"\nnode tick on the 5-axis spiral (fcp step + tool tip + tool axis, scalar): {1e6 * tick:.1f} us")

    started = time.perf_counter()
    arc_length_inverse(curve, table, s)
    print(f"\nexact arc-length inverse (offline reference) of {s.size} samples: {time.perf_counter() - started:.3f} s")


if __name__ == "__main__":
    main()
