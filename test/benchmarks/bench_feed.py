"""Feed scheduling benchmark (thesis Sec. 4.7): cycle time and schedule compute time.

For the 5-axis spiral of Eq. 4.96 and the fitted fan (``nurbs_cnc.examples.fan_toolpath``, the
project's stand-in for the thesis' unpublished 89 points: 125 x 125 mm, 602 mm, quintic with 55
control points, four turns of 0.3 1/mm), in one run:

* cycle time of our limited-jerk and smooth profiles,
* against TOPP-RA (toppra; same drive velocity / acceleration limits, V_max and A_max on the
  path speed, the geometric feed limits; it ignores jerk, so it is a lower bound),
* against a constant-feed profile (our planner held to a single plateau: one feed for the whole
  path, jerk-limited start and stop, under the same constraints),
* with the thesis' constraint curve alone (transitions always at A_max, J_max; scales = (1,)),
* against the thesis' reported figures,
* the schedule compute time (constraint curve + planning; the thesis: 7.61 s in MATLAB, fan),
* the largest drive usage of the 1 ms axis references (numerical derivatives, Eq. 4.93-4.94),
* for the fan, the feed at its four turns (thesis: 20 mm/s) and constant-feed times at 20 and 50
  mm/s (thesis: 30.16 s and 12.17 s).

Targets: <= 1.5x TOPP-RA with jerk honoured; spiral schedule < 1 s.

Whole programs (core.feed.program_schedule), built from exact lines and arcs
(test/core/feed/programs.py): a 2-D plate with rapids, corners, a tangent corner arc and a circle;
a dense polyline (2000 points) fitted as one segment (a least-squares cubic, scipy); a long program
of 20,000 short G1 lines with a stop at every corner; the corpus' 20,333-block ball-nose finish read,
segmented and fitted by the program reader (5-axis machine). Per program: segments, the time to build
the segments (read + fit for the corpus program; NURBS + tables for the others) and to schedule, the cycle time
with exact stops, the naive peer (each stop-to-stop stretch at one constant feed, the lowest its
limits allow, jerk-limited start and stop) and, for single smooth segments, TOPP-RA's optimum.
Target: the 20,000-block program's read + fit + schedule under 60 s, the schedule a small share.
Run: .venv/bin/python test/benchmarks/bench_feed.py [--programs-only]
"""
from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np
from scipy.interpolate import make_lsq_spline

from nurbs_cnc.core.errors import NurbsCncError
from nurbs_cnc.core.feed import ConstraintCurve, FeedLimits, FeedScheduler
from nurbs_cnc.core.feed.schedule import schedule_toolpath, toolpath_constraint_curve
from nurbs_cnc.core.geometry import arc_length_inverse
from nurbs_cnc.core.geometry import DoubleSpline, NurbsCurve, arc_length
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.io.toolpath_document import ToolpathDocument

THESIS = {
    "spiral": {"duration_s": 4.19},
    "fan": {"duration_s": 6.795, "constant_20_s": 30.16, "constant_50_s": 12.17, "matlab_schedule_s": 7.61,
            "sharp_feed": 20.0},
}


def _knots(n: int, p: int) -> np.ndarray:
    return np.concatenate([np.zeros(p + 1), np.linspace(0.0, 1.0, n - p + 1)[1:-1], np.ones(p + 1)])


def spiral_document() -> ToolpathDocument:
    """Eq. 4.96 over [0, 4 pi], 100 points, 21 control points, quintic; tool axis 10 mm."""
    u = np.linspace(0.0, 4.0 * np.pi, 100)
    tip = np.column_stack([15 * np.cos(u) + 5 * np.sin(u), 15 * np.sin(u) - 5 * np.cos(u), 15 * u])
    A, C = -np.arccos(np.sin(u) / np.sqrt(5.0)), -np.arctan(np.cos(u) / np.sqrt(5.0))
    O = np.column_stack([np.sin(A) * np.sin(C), np.sin(A) * np.cos(C), np.cos(A)])
    x, knots = u / u[-1], _knots(21, 5)
    lower = NurbsCurve(make_lsq_spline(x, tip, knots, k=5).c, knots, 5)
    upper = NurbsCurve(make_lsq_spline(x, tip + 10.0 * O, knots, k=5).c, knots, 5)
    return ToolpathDocument.from_spline(DoubleSpline(lower, upper), source="spiral_eq_4_96",
                                        arc_length=arc_length(lower, 1e-12))


def fan_document() -> ToolpathDocument:
    """The fitted fan example (cached fit, arc-length table at 1e-12)."""
    from nurbs_cnc.examples import fan_toolpath

    return fan_toolpath.document()


def turn_displacements(document, height: float = 0.15) -> np.ndarray:
    """s [mm] of the tool tip's curvature peaks above ``height`` 1/mm."""
    from scipy.signal import find_peaks

    tip, table = document.spline().tool_tip, document.arc_length
    u = np.linspace(*tip.domain, 200001)
    peaks, _ = find_peaks(tip.curvature(u), height=height, distance=2000)
    return np.interp(u[peaks], table.u, table.s)


def feed_at(profile, s_query, Ts: float = 1e-3) -> np.ndarray:
    _, s = profile.sample(Ts)
    return profile.f(Ts * np.searchsorted(s, s_query))


CASES = {
    "spiral": (spiral_document, "five_axis_trt", FeedLimits(V_max=250.0, A_max=1000.0, J_max=1.0e4)),
    "fan": (fan_document, "xy_table",
            FeedLimits(V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)),
}


def axis_samples(document, machine, s):
    spline = document.spline()
    u = arc_length_inverse(spline.tool_tip, document.arc_length, s)
    C = spline.position(u)
    if C.shape[1] == 2:
        C = np.column_stack([C, np.zeros(len(u))])
    O = spline.orientation(u, 0)[0] if spline.has_orientation else None
    return kinematics_for(machine).inverse(C, O).Q


def drive_usage(document, machine, profile, Ts=1e-3) -> float:
    """Largest |derivative| / limit of the axis references at Ts (Eq. 4.93-4.94)."""
    _, s = profile.sample(Ts)
    Q = axis_samples(document, machine, s)
    v = (Q[2:] - Q[:-2]) / (2 * Ts)
    a = (v[2:] - v[:-2]) / (2 * Ts)
    j = (a[2:] - a[:-2]) / (2 * Ts)
    return max(float((np.abs(x).max(axis=0) / np.array(machine.limits(k))).max())
               for x, k in ((v, "velocity"), (a, "acceleration"), (j, "jerk")))


def toppra_time(document, machine, limits: FeedLimits, curve: ConstraintCurve) -> tuple[float, float]:
    """TOPP-RA duration with the drive velocity and acceleration limits, V_max / A_max on the path
    speed (a virtual axis equal to s) and the geometric limits as a varying speed limit."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    logging.getLogger("toppra").setLevel(logging.ERROR)
    S = curve.length
    ss = np.linspace(0.0, S, 2001)
    path = ta.SplineInterpolator(ss, np.column_stack([axis_samples(document, machine, ss), ss]))
    n = len(machine.axes)
    v = np.array(list(machine.limits("velocity")) + [np.inf])
    a = np.array(list(machine.limits("acceleration")) + [limits.A_max])
    rows = curve.limits
    geometric = np.minimum.reduce([rows[0], rows[4], rows[5]])      # V_max, curvature, chord

    def vlim(s):
        out = np.column_stack([-v, v]).astype(float)
        g = float(np.interp(s, curve.s, geometric))
        out[n] = (-g, g)
        return out

    started = time.perf_counter()
    for points in (1000, 1500, 800, 1200, 600):       # seidel can fail on some grids ("not controllable")
        instance = algo.TOPPRA([constraint.JointVelocityConstraintVarying(vlim),
                                constraint.JointAccelerationConstraint(np.column_stack([-a, a]))],
                               path, gridpoints=np.linspace(0.0, S, points), parametrizer="ParametrizeConstAccel")
        trajectory = instance.compute_trajectory(0.0, 0.0)
        if trajectory is not None:
            return float(trajectory.duration), time.perf_counter() - started
    return float("nan"), time.perf_counter() - started


def best_of(fn, repeat=3):
    times, value = [], None
    for _ in range(repeat):
        started = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - started)
    return value, min(times)


def main() -> None:
    print(f"{'case':8s} {'profile':22s} {'T [s]':>8s} {'TOPP-RA':>8s} {'ratio':>6s} {'const':>8s} "
          f"{'thesis':>7s} {'sched [s]':>9s} {'usage':>6s}")
    for name, (build, machine_name, limits) in CASES.items():
        document, machine = build(), load_machine(machine_name)
        spline, table = document.spline(), document.arc_length
        curve = toolpath_constraint_curve(spline, table, machine, limits)
        topp, topp_cpu = toppra_time(document, machine, limits, curve)
        constant = FeedScheduler(level_ratio=1e12).plan(curve)
        rows = [("limited-jerk", limits), ("smooth", limits),
                ("limited-jerk, thesis", dataclasses.replace(limits, scales=(1.0,)))]
        for label, lim in rows:
            shape = label.split(",")[0]
            try:
                result, cpu = best_of(lambda: schedule_toolpath(spline, table, machine, lim, profile=shape))
            except NurbsCncError as error:
                print(f"{name:8s} {label:22s} {'-':>8s}  ({str(error)[:70]}...)")
                continue
            usage = drive_usage(document, machine, result.profile, machine.sample_time)
            print(f"{name:8s} {label:22s} {result.duration:8.3f} {topp:8.3f} {result.duration / topp:6.2f} "
                  f"{constant.duration:8.3f} {THESIS[name]['duration_s']:7.3f} {cpu:9.3f} {usage:6.3f}")
            if name == "fan":
                turns = np.round(feed_at(result.profile, turn_displacements(document)), 1)
                print(f"{'':8s}   feed at the four turns {turns} mm/s (thesis {THESIS['fan']['sharp_feed']} mm/s)")
        print(f"{'':8s} constant feed {constant.plateaus[0].feed:.2f} mm/s; {curve.s.size} grid points; "
              f"TOPP-RA compute {topp_cpu:.3f} s; length {curve.length:.3f} mm")
        if name == "fan":
            fixed = {v: FeedScheduler().plan(ConstraintCurve.from_feed([0.0, curve.length], [v, v], limits.A_max,
                                                                       limits.J_max)).duration for v in (20.0, 50.0)}
            print(f"{'':8s} constant 20 / 50 mm/s (limited-jerk start and stop, drives ignored): "
                  f"{fixed[20.0]:.2f} / {fixed[50.0]:.2f} s; 50 mm/s exceeds the thesis' curve on "
                  f"{np.mean(curve.ladder[0] < 50.0) * 100:.1f} % of the grid")
    fan = THESIS["fan"]
    print(f"thesis fan: {fan['duration_s']} s multi-segment, {fan['constant_20_s']} s at 20 mm/s, "
          f"{fan['constant_50_s']} s at 50 mm/s, schedule {fan['matlab_schedule_s']} s (MATLAB, 2.16 GHz laptop); "
          "our fan is the project's stand-in of the same size and length, not the thesis' geometry")
    print("targets: ratio <= 1.5 (jerk honoured, TOPP-RA ignores it); spiral schedule < 1 s; usage <= 1.01")


def plate():
    from programs import plate_program

    return plate_program(z=0.0, feed=50.0), "xy_table"


def dense_fitted(points: int = 2000):
    """A wavy 2-D path sampled at 2000 points, fitted by one least-squares cubic (a CAM run of short
    blocks fitted as one segment)."""
    from scipy.interpolate import make_lsq_spline

    from nurbs_cnc.core.program import Program, Segment

    t = np.linspace(0.0, 1.0, points)
    xy = np.column_stack([20.0 + 260.0 * t, 150.0 + 60.0 * np.sin(6 * np.pi * t) * np.cos(2 * np.pi * t)])
    knots = _knots(points // 10, 3)
    tip = NurbsCurve(make_lsq_spline(t, xy, knots, k=3).c, knots, 3)
    return Program.single(DoubleSpline(tip), arc_length(tip, 1e-10), feed=150.0, source_lines=(1, points)), "xy_table"


def long_program(blocks: int = 20000):
    """20,000 short G1 lines (0.4-1 mm) of a raster finish with small turns at every block."""
    from programs import polyline_program

    rng = np.random.default_rng(14)
    angle = np.cumsum(rng.normal(0.0, 0.3, blocks))
    step = rng.uniform(0.4, 1.0, blocks)
    points = np.cumsum(np.column_stack([np.cos(angle), np.sin(angle)]) * step[:, None], axis=0)
    # Fold into the 300 x 300 mm table: reflect at its walls.
    points = 150.0 + points
    points = np.abs((points - 10.0 + 280.0) % 560.0 - 280.0) + 10.0
    return polyline_program([tuple(p) for p in np.vstack([[150.0, 150.0], points])], feed=120.0), "xy_table"


def ballnose_finish():
    """The corpus' 20,333-block ball-nose finish (test/data/programs), read, segmented and fitted
    with default options (FCPs included): the issue's 60 s target covers this and the schedule."""
    from pathlib import Path

    from nurbs_cnc.pipeline.part_program import build_program

    built = build_program(Path(__file__).resolve().parents[1] / "data" / "programs" / "ballnose_finish.nc")
    return built.program, "five_axis_trt"


PROGRAMS = {"plate": plate, "dense fitted": dense_fitted, "20k lines": long_program,
            "ballnose 20k": ballnose_finish}
LIMITS_5AXIS = FeedLimits(V_max=250.0, A_max=1000.0, J_max=1.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)
PROGRAM_LIMITS = FeedLimits(V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)


def toppra_segment(segment, machine, limits) -> float:
    """TOPP-RA's optimum on one smooth segment (same velocity / acceleration limits, A_max on the
    path speed, the programmed feed and the geometric limits as a speed limit)."""
    from nurbs_cnc.core.feed.schedule import toolpath_constraint_curve

    capped = dataclasses.replace(limits, V_max=min(limits.V_max, segment.feed or limits.V_max))
    document = ToolpathDocument.from_spline(segment.spline, source="segment", arc_length=segment.table)
    return toppra_time(document, machine, capped, toolpath_constraint_curve(document.spline(), document.arc_length, machine, capped))[0]


def programs_main() -> None:
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core" / "feed"))
    from nurbs_cnc.core.feed.program_schedule import schedule_program

    print(f"\n{'program':13s} {'segments':>8s} {'build [s]':>9s} {'sched [s]':>9s} {'T stops [s]':>11s} "
          f"{'naive [s]':>9s} {'naive/T':>7s} {'TOPP-RA':>8s} {'T/TOPP':>6s} {'usage':>6s}")
    for name, build in PROGRAMS.items():
        started = time.perf_counter()
        program, machine_name = build()
        built = time.perf_counter() - started
        machine = load_machine(machine_name)
        limits = PROGRAM_LIMITS if machine.kinematics == "xy_table" else LIMITS_5AXIS
        started = time.perf_counter()
        result = schedule_program(program, machine, limits)
        scheduled = time.perf_counter() - started
        naive = schedule_program(program, machine, limits, level_ratio=1e12)
        topp = "-"
        ratio = "-"
        if len(program) == 1:
            optimum = toppra_segment(program.segments[0], machine, PROGRAM_LIMITS)
            topp, ratio = f"{optimum:8.3f}", f"{result.duration / optimum:6.2f}"
        usage = program_usage(program, result, machine) if machine.kinematics == "xy_table" else float("nan")
        print(f"{name:13s} {len(program):8d} {built:9.2f} {scheduled:9.2f} {result.duration:11.3f} "
              f"{naive.duration:9.3f} {naive.duration / result.duration:7.2f} {topp:>8s} {ratio:>6s} {usage:6.3f}")
        if name == "plate":
            arcs = [i for i, seg in enumerate(program.segments) if seg.kind == "arc"]
            for i in arcs:
                optimum = toppra_segment(program.segments[i], machine, PROGRAM_LIMITS)
                alone = schedule_program(type(program).single(program.segments[i].spline, program.segments[i].table,
                                                              feed=program.segments[i].feed, kind="arc"),
                                         machine, PROGRAM_LIMITS)
                print(f"{'':13s}   arc segment {i} alone: {alone.duration:.3f} s, TOPP-RA {optimum:.3f} s "
                      f"(ratio {alone.duration / optimum:.2f}; TOPP-RA ignores jerk)")
    print("targets: ballnose 20k read + fit + schedule < 60 s (build + sched), schedule a small share; "
          "usage <= 1.01; T <= naive")


def program_usage(program, result, machine) -> float:
    """Largest |derivative| / limit of the 1 ms axis samples of the whole program (Eq. 4.93-4.94)."""
    Ts = machine.sample_time
    _, s = result.profile.sample(Ts)
    index = result.segment_at(s)
    tips = np.zeros((s.size, 3))
    for i, seg in enumerate(program.segments):
        mask = index == i
        if mask.any():
            local = np.clip(s[mask] - result.breaks[i], 0.0, seg.length)
            tip = seg.spline.position(arc_length_inverse(seg.spline.tool_tip, seg.table, local))
            tips[mask, :tip.shape[1]] = tip
    Q = kinematics_for(machine).inverse(tips, None).Q
    v = (Q[2:] - Q[:-2]) / (2 * Ts)
    a = (v[2:] - v[:-2]) / (2 * Ts)
    j = (a[2:] - a[:-2]) / (2 * Ts)
    return max(float((np.abs(x).max(axis=0) / np.array(machine.limits(k))).max())
               for x, k in ((v, "velocity"), (a, "acceleration"), (j, "jerk")))


if __name__ == "__main__":
    import sys as _sys

    if "--programs-only" not in _sys.argv:
        main()
    programs_main()
