"""Scheduling real toolpaths through the geometry and kinematics cores: the 5-axis spiral of
Eq. 4.96 (Sec. 4.7) on the table-tilter, the fitted fan (the feed study of Figs. 4.16-4.17) and the
extreme-knot curve on the X-Y table. The axis references are sampled at 1 ms and differentiated
numerically as in Eq. 4.93-4.94."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import make_lsq_spline

from nurbs_cnc.core.feed import CONSTRAINTS, FeedLimits, ScheduleStatus
from nurbs_cnc.core.feed.schedule import schedule_toolpath, toolpath_constraint_curve
from nurbs_cnc.core.geometry import arc_length_inverse
from nurbs_cnc.core.geometry import DoubleSpline, NurbsCurve, arc_length
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.io.toolpath_document import ToolpathDocument

from .conftest import check_planned

SPIRAL = dict(duration_s=4.19, max_feed=84.0)          # thesis result, Fig. 4.21 (seed_cases.yaml)
THESIS_FAN = dict(cycle_time_s=6.795, sharp_feed=20.0, length_mm=601.371)   # Sec. 4.7 (seed_cases.yaml)
TOOL_AXIS_MM = 10.0


def spiral_document(points: int = 100, control_points: int = 21, degree: int = 5) -> ToolpathDocument:
    """Eq. 4.96 over u in [0, 4 pi] (seed_cases length_note), fitted by least squares with uniform
    knots: tool tip and tool-axis top (tip + H O, O from Eq. 4.32) share the knots."""
    u = np.linspace(0.0, 4.0 * np.pi, points)
    tip = np.column_stack([15 * np.cos(u) + 5 * np.sin(u), 15 * np.sin(u) - 5 * np.cos(u), 15 * u])
    A = -np.arccos(np.sin(u) / np.sqrt(5.0))
    C = -np.arctan(np.cos(u) / np.sqrt(5.0))
    O = np.column_stack([np.sin(A) * np.sin(C), np.sin(A) * np.cos(C), np.cos(A)])
    x = u / u[-1]
    inner = np.linspace(0.0, 1.0, control_points - degree + 1)[1:-1]
    knots = np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])
    lower = NurbsCurve(make_lsq_spline(x, tip, knots, k=degree).c, knots, degree)
    upper = NurbsCurve(make_lsq_spline(x, tip + TOOL_AXIS_MM * O, knots, k=degree).c, knots, degree)
    return ToolpathDocument.from_spline(DoubleSpline(lower, upper), source="spiral_eq_4_96",
                                        arc_length=arc_length(lower, 1e-12))


def axis_references(document, machine, profile, Ts: float):
    """Q(k Ts) through u(s) and the inverse kinematics, and their derivatives by Eq. 4.93-4.94."""
    spline = document.spline()
    _, s = profile.sample(Ts)
    u = arc_length_inverse(spline.tool_tip, document.arc_length, s)
    C = spline.position(u)
    if C.shape[1] == 2:
        C = np.column_stack([C, np.zeros(len(u))])
    O = spline.orientation(u, 0)[0] if spline.has_orientation else None
    Q = kinematics_for(machine).inverse(C, O).Q
    v = (Q[2:] - Q[:-2]) / (2 * Ts)
    a = (v[2:] - v[:-2]) / (2 * Ts)
    j = (a[2:] - a[:-2]) / (2 * Ts)
    return Q, v, a, j


def usage(machine, v, a, j) -> dict:
    return {kind: np.abs(x).max(axis=0) / np.array(machine.limits(kind))
            for kind, x in (("velocity", v), ("acceleration", a), ("jerk", j))}


@pytest.fixture(scope="module")
def spiral():
    return spiral_document(), load_machine("five_axis_trt")


@pytest.mark.parametrize("shape", ["limited-jerk", "smooth"])
def test_spiral_beats_thesis_time_within_every_drive_limit(spiral, shape):
    document, machine = spiral
    limits = FeedLimits(V_max=250.0, A_max=1000.0, J_max=1.0e4, Ts=machine.sample_time)   # Table 4.4 machine
    result = schedule_toolpath(document.spline(), document.arc_length, machine, limits, profile=shape)
    check_planned(result)
    assert result.profile.length == pytest.approx(273.878, abs=0.01)       # seed_cases length_note
    assert result.duration <= SPIRAL["duration_s"]
    # Eq. 4.96 with Table 4.4 asks more jerk of the A drive than J_max = 1e4 leaves: the thesis'
    # curve is infeasible in places (so the thesis saw rotary jerk violations); the ladder is not.
    assert result.status is ScheduleStatus.LIMITED_BY_DRIVES
    assert result.curve.summary()["nominal_infeasible_share"] > 0.05
    _, v, a, j = axis_references(document, machine, result.profile, machine.sample_time)
    for kind, ratio in usage(machine, v, a, j).items():
        assert ratio.max() <= 1.01, f"{kind}: {dict(zip(machine.axis_names, np.round(ratio, 4)))}"
    # The limits are used, not just respected: some drive runs at its velocity limit.
    assert usage(machine, v, a, j)["velocity"].max() >= 0.95


def test_spiral_constraint_curve_is_the_thesis_one_at_scale_1(spiral):
    """With only the thesis' scale, the curve is Eq. 4.76-4.77 with A_max, J_max and is zero where
    the drives cannot follow them."""
    document, machine = spiral
    spline, table = document.spline(), document.arc_length
    thesis = toolpath_constraint_curve(spline, table, machine, FeedLimits(250.0, 1000.0, 1e4, scales=(1.0,)))
    ladder = toolpath_constraint_curve(spline, table, machine, FeedLimits(250.0, 1000.0, 1e4))
    common, i, k = np.intersect1d(thesis.s, ladder.s, return_indices=True)
    assert common.size > 0.5 * thesis.s.size
    np.testing.assert_array_equal(thesis.ladder[0][i], ladder.ladder[0][k])
    assert np.all(thesis.ladder[0][i] <= ladder.feed[k])
    assert thesis.nominal.min() == 0.0 and ladder.feed.min() > 50.0
    assert np.all(np.diff(ladder.ladder, axis=0) >= 0)


def test_arc_length_inverse_matches_quadrature(spiral):
    document, _ = spiral
    curve = document.spline().tool_tip
    s = np.linspace(0.0, document.arc_length.length, 23)
    u = arc_length_inverse(curve, document.arc_length, s)
    speed = lambda x: float(np.linalg.norm(curve(x, 1)))  # noqa: E731
    breaks = curve.breakpoints()
    for target, value in zip(s[1:], u[1:]):
        points = breaks[(breaks > 0) & (breaks < value)]
        length = quad(speed, 0.0, value, points=points if points.size else None, epsabs=1e-12, epsrel=1e-13,
                      limit=200)[0]
        assert length == pytest.approx(target, abs=1e-9)
    assert u[0] == curve.domain[0] and u[-1] == pytest.approx(curve.domain[1], abs=1e-14)


FAN_LIMITS = FeedLimits(V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)   # Sec. 4.7


def turn_displacements(document, height: float = 0.15) -> np.ndarray:
    """s [mm] of the tool tip's curvature peaks above ``height`` 1/mm (the fan's four turns)."""
    from scipy.signal import find_peaks

    tip, table = document.spline().tool_tip, document.arc_length
    u = np.linspace(*tip.domain, 200001)
    peaks, _ = find_peaks(tip.curvature(u), height=height, distance=2000)
    return np.interp(u[peaks], table.u, table.s)


@pytest.fixture(scope="module")
def fan_schedules():
    """The fitted fan (nurbs_cnc.examples.fan_toolpath) on the X-Y table with the Sec. 4.7 feed
    study limits, with the scale ladder and with the thesis' curve alone (scales = (1,))."""
    from nurbs_cnc.examples import fan_toolpath

    document, machine = fan_toolpath.document(), load_machine("xy_table")
    runs = {"ladder": FAN_LIMITS, "thesis": dataclasses.replace(FAN_LIMITS, scales=(1.0,))}
    spline, table = document.spline(), document.arc_length
    return document, machine, {name: schedule_toolpath(spline, table, machine, limits) for name, limits in runs.items()}


def feed_at(profile, s_query, Ts: float = 1e-3) -> np.ndarray:
    _, s = profile.sample(Ts)
    t = np.arange(s.size) * Ts
    return profile.f(t[np.searchsorted(s, s_query)])


@pytest.mark.parametrize("which", ["ladder", "thesis"])
def test_fan_feed_study_keeps_every_drive_limit(fan_schedules, which):
    """Sec. 4.7: 'none of the axes exceeded the specified kinematic velocity, acceleration and jerk
    limits' - checked on the 1 ms axis references by Eq. 4.93-4.94."""
    document, machine, results = fan_schedules
    result = results[which]
    check_planned(result)
    assert result.status is ScheduleStatus.OK
    _, v, a, j = axis_references(document, machine, result.profile, 1e-3)
    for kind, ratio in usage(machine, v, a, j).items():
        assert ratio.max() <= 1.01, f"{kind}: {dict(zip(machine.axis_names, np.round(ratio, 4)))}"


def test_fan_feed_study_against_the_thesis(fan_schedules):
    """Figs. 4.16-4.17: the constraint curve is dominated by the drives' jerk constraints, four
    low-feed segments sit at the sharp curves, 20 mm/s there, 6.795 s in all. The thesis' curve
    alone (A_max, J_max reserved everywhere) reproduces that on the fitted fan; the ladder, which
    lets each plateau choose gentler transitions, is faster within the same drive limits."""
    document, machine, results = fan_schedules
    thesis, ladder = results["thesis"], results["ladder"]
    turns = turn_displacements(document)
    assert turns.size == 4
    at_turns = {name: feed_at(result.profile, turns) for name, result in results.items()}
    print(f"\nfan feed study: thesis' curve {thesis.duration:.3f} s (thesis {THESIS_FAN['cycle_time_s']} s), "
          f"turn feeds {np.round(at_turns['thesis'], 1)} mm/s (thesis {THESIS_FAN['sharp_feed']}); "
          f"ladder {ladder.duration:.3f} s, turn feeds {np.round(at_turns['ladder'], 1)} mm/s; "
          f"length {thesis.profile.length:.3f} mm (thesis {THESIS_FAN['length_mm']})")
    assert thesis.duration == pytest.approx(THESIS_FAN["cycle_time_s"], rel=0.05)
    assert np.all(np.abs(at_turns["thesis"] - THESIS_FAN["sharp_feed"]) <= 5.0)
    # Where the thesis' curve drops below the study's 50 mm/s: four stretches, one per turn, bound
    # by the jerk constraint (Eq. 4.77) - so constant 50 mm/s would break it at the four turns.
    curve = thesis.curve
    low = curve.ladder[0] < 50.0
    starts, ends = np.flatnonzero(np.diff(low.astype(int)) == 1) + 1, np.flatnonzero(np.diff(low.astype(int)) == -1)
    assert starts.size == ends.size == 4
    for turn, i0, i1 in zip(turns, starts, ends):
        assert curve.s[i0] < turn < curve.s[i1]
    assert np.all(np.array(CONSTRAINTS)[curve.active[low]] == "jerk")
    # The ladder: same limits, faster, and faster through every turn.
    assert ladder.duration < 0.8 * thesis.duration
    assert np.all(at_turns["ladder"] > 2.0 * at_turns["thesis"])


def test_xy_extreme_knot_curve():
    """The extreme-knot curve of Fig. 3.25 (a cluster of eight knots) on the X-Y table with the fan
    feed study's limits (Sec. 4.7): guarantees hold and no drive exceeds a limit at 1 ms."""
    from nurbs_cnc.examples import build

    document = build("extreme_knot")
    machine = load_machine("xy_table")
    limits = FeedLimits(V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)
    result = schedule_toolpath(document.spline(), document.arc_length, machine, limits)
    check_planned(result)
    assert result.status is ScheduleStatus.OK
    _, v, a, j = axis_references(document, machine, result.profile, 1e-3)
    for kind, ratio in usage(machine, v, a, j).items():
        assert ratio.max() <= 1.01, kind
