"""Scheduling real toolpaths through the geometry and kinematics cores: the 5-axis spiral of
Eq. 4.96 (Sec. 4.7) on the table-tilter, and the extreme-knot curve on the X-Y table. The axis
references are sampled at 1 ms and differentiated numerically as in Eq. 4.93-4.94."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import make_lsq_spline

from nurbs_cnc.core.feed import FeedLimits, ScheduleStatus
from nurbs_cnc.core.feed.schedule import schedule_toolpath, toolpath_constraint_curve
from nurbs_cnc.core.geometry import arc_length_inverse
from nurbs_cnc.core.geometry import DoubleSpline, NurbsCurve, arc_length
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.io.toolpath_document import ToolpathDocument

from .conftest import check_planned

SPIRAL = dict(duration_s=4.19, max_feed=84.0)          # thesis result, Fig. 4.21 (seed_cases.yaml)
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
    result = schedule_toolpath(document, machine, limits, profile=shape)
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
    thesis = toolpath_constraint_curve(document, machine, FeedLimits(250.0, 1000.0, 1e4, scales=(1.0,)))
    ladder = toolpath_constraint_curve(document, machine, FeedLimits(250.0, 1000.0, 1e4))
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


def fan_stand_in() -> ToolpathDocument:
    """The thesis does not list the fan's 89 points: a four-petal rose of the same 125 mm size and
    about the same length (605.5 mm vs 602.075 mm), quintic with 55 control points (Sec. 4.7)."""
    theta = np.pi / 4 + np.linspace(0.0, 2.0 * np.pi, 4001)
    r = 62.5 * np.cos(2.0 * theta)
    P = np.column_stack([150.0 + r * np.cos(theta), 150.0 + r * np.sin(theta)])
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    knots = np.concatenate([np.zeros(6), np.linspace(0.0, 1.0, 51)[1:-1], np.ones(6)])
    tip = NurbsCurve(make_lsq_spline(d / d[-1], P, knots, k=5).c, knots, 5)
    return ToolpathDocument.from_spline(DoubleSpline(tip), source="fan_stand_in", arc_length=arc_length(tip, 1e-12))


@pytest.mark.parametrize("scales", [None, (1.0,)])
def test_fan_stand_in_feed_study(scales):
    """Sec. 4.7 feed study limits (V_max 200, A 4905, J 5e4, ER 1 um, k* 2) on the X-Y table: no
    drive limit is exceeded at 1 ms, with the ladder and with the thesis' curve alone."""
    document = fan_stand_in()
    machine = load_machine("xy_table")
    extra = {} if scales is None else {"scales": scales}
    limits = FeedLimits(V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0, **extra)
    result = schedule_toolpath(document, machine, limits)
    check_planned(result)
    assert result.status is ScheduleStatus.OK
    _, v, a, j = axis_references(document, machine, result.profile, 1e-3)
    for kind, ratio in usage(machine, v, a, j).items():
        assert ratio.max() <= 1.01, kind
    # The thesis' curve reserves A_max and J_max everywhere, so it is the slower of the two.
    if scales is not None:
        assert result.duration > schedule_toolpath(document, machine, FeedLimits(
            V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)).duration


def test_xy_extreme_knot_curve():
    """The extreme-knot curve of Fig. 3.25 (a cluster of eight knots) on the X-Y table with the fan
    feed study's limits (Sec. 4.7): guarantees hold and no drive exceeds a limit at 1 ms."""
    from nurbs_cnc.examples import build

    document = build("extreme_knot")
    machine = load_machine("xy_table")
    limits = FeedLimits(V_max=200.0, A_max=4905.0, J_max=5.0e4, chord_error=1e-3, Ts=1e-3, k_star=2.0)
    result = schedule_toolpath(document, machine, limits)
    check_planned(result)
    assert result.status is ScheduleStatus.OK
    _, v, a, j = axis_references(document, machine, result.profile, 1e-3)
    for kind, ratio in usage(machine, v, a, j).items():
        assert ratio.max() <= 1.01, kind
