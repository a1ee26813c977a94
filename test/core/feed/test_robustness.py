"""A schedule never raises on valid input: the planner's settle step on a plateau the scale choice
sinks below its neighbours (the `_settle` crash of issue 14), seeded fuzzing of the planner and of
whole toolpaths, and the transition-scale ladder extending itself where the drives need it.

Every profile is checked independently of the planner: sampled at Ts, differentiated numerically
(Eq. 4.93-4.94) for the tangential V_max / A_max / J_max and, through the kinematics, for every
drive's limits, within the project's 1 % tolerance; on the X-Y table it may not beat TOPP-RA's
time-optimal profile under the same velocity and acceleration limits (TOPP-RA ignores jerk)."""
from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError, LimitError
from nurbs_cnc.core.feed import AxisLimits, ConstraintCurve, DEFAULT_SCALES, FeedLimits, FeedScheduler
from nurbs_cnc.core.feed.constraints import MIN_AUTO_SCALE, extend_scales, scale_bound
from nurbs_cnc.core.feed.planner import _partition, _Plan
from nurbs_cnc.core.feed.schedule import schedule_toolpath, toolpath_constraint_curve
from nurbs_cnc.core.geometry import arc_length_inverse
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.core.machine import load_machine

from .conftest import check_planned
from .random_paths import KINDS, circling_axis, random_path

TOLERANCE = 1.01


def test_cruise_plateau_sunk_below_both_neighbours():
    """The root cause of `max() arg is an empty sequence` in _settle: a cruise-only plateau (scale
    0) that has to host transitions takes a positive scale whose ladder row is below both its
    neighbours; it then hosts nothing and must hand the transitions to them, not look for a
    lower neighbour it no longer has."""
    s = np.linspace(0.0, 30.0, 31)
    feed = np.where((s > 10) & (s < 20), 200.0, 100.0)
    ladder = np.vstack([np.where((s > 11.5) & (s < 18.5), 50.0, 100.0), feed])
    curve = ConstraintCurve(s, feed, 1000.0, 1.0e4, scales=(1.0, 0.0), ladder=ladder)
    plan = _Plan(curve, "limited-jerk")
    runs = _partition(np.minimum(curve.feed[:-1], curve.feed[1:]), 1.1)
    assert runs == [(0, 11), (11, 19), (19, 30)]
    nodes = plan.level(runs, [0, 1, 0])                      # the middle plateau starts cruise-only
    middle = nodes[1]
    assert middle.scale == 0 and middle.level == 50.0
    assert nodes[0].level <= 100.0 and nodes[2].level <= 100.0
    check_planned(FeedScheduler(level_ratio=1.1).plan(curve))


def random_curve(rng: np.random.Generator) -> ConstraintCurve:
    """Many short plateaus, near-equal levels, steps of a few ulps, tiny cells, tiny and huge S."""
    n = int(rng.integers(3, 120))
    S = float(10.0 ** rng.uniform(-3, 3))
    s = np.unique(np.concatenate([[0.0, S], np.sort(rng.uniform(0.0, S, n))]))
    kind = int(rng.integers(0, 4))
    if kind == 0:
        feed = rng.uniform(1.0, 200.0, s.size)
    elif kind == 1:
        feed = 100.0 * (1.0 + 1e-12 * rng.standard_normal(s.size))
    elif kind == 2:
        feed = rng.choice([5.0, 50.0, 50.0 * (1 + 1e-15), 51.0, 200.0], s.size)
    else:
        feed = 10.0 ** rng.uniform(-3, 2.5, s.size)
    scales = DEFAULT_SCALES
    ladder = feed * np.sort(rng.uniform(0.0, 1.0, (len(scales), s.size)), axis=0)
    ladder[:-1] *= rng.random((len(scales) - 1, s.size)) > 0.1           # infeasible in places
    ladder[-2] = np.maximum(ladder[-2], 1e-3 * feed)                       # the last positive scale is not
    ladder[-1] = feed
    return ConstraintCurve(s, feed, float(10.0 ** rng.uniform(1, 4)), float(10.0 ** rng.uniform(2, 6)),
                           scales=scales, ladder=ladder)


@pytest.mark.parametrize("seed", range(12))
def test_planner_fuzz(seed):
    rng = np.random.default_rng(seed)
    for _ in range(4):
        curve = random_curve(rng)
        for shape in ("limited-jerk", "smooth"):
            check_planned(FeedScheduler(shape).plan(curve))


def fd(x: np.ndarray, Ts: float):
    """|v|, |a|, |j| maxima by central differences (Eq. 4.93-4.94), per column."""
    v = (x[2:] - x[:-2]) / (2 * Ts)
    a = (v[2:] - v[:-2]) / (2 * Ts)
    j = (a[2:] - a[:-2]) / (2 * Ts)
    return [np.abs(y).max(axis=0) for y in (v, a, j)]


def axis_samples(spline, table, machine, s):
    u = arc_length_inverse(spline.tool_tip, table, s)
    C = spline.position(u)
    if C.shape[1] == 2:
        C = np.column_stack([C, np.zeros(len(u))])
    O = spline.orientation(u, 0)[0] if spline.has_orientation else None
    return kinematics_for(machine).inverse(C, O).Q


def toppra_time(spline, table, machine, limits: FeedLimits, curve) -> float:
    """TOPP-RA's time-optimal duration under the drive velocity / acceleration limits, A_max on the
    path speed (an extra axis equal to s) and the geometric and V_max limits as a speed limit."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    logging.getLogger("toppra").setLevel(logging.ERROR)
    S = table.length
    ss = np.linspace(0.0, S, 1501)
    path = ta.SplineInterpolator(ss, np.column_stack([axis_samples(spline, table, machine, ss), ss]))
    n = len(machine.axes)
    v = np.array(list(machine.limits("velocity")) + [np.inf])
    a = np.array(list(machine.limits("acceleration")) + [limits.A_max])
    geometric = np.minimum.reduce([curve.limits[0], curve.limits[4], curve.limits[5]])

    def vlim(x):
        out = np.column_stack([-v, v]).astype(float)
        g = float(np.interp(x, curve.s, geometric))
        out[n] = (-g, g)
        return out

    for points in (1000, 1200, 800):
        instance = algo.TOPPRA([constraint.JointVelocityConstraintVarying(vlim),
                                constraint.JointAccelerationConstraint(np.column_stack([-a, a]))],
                               path, gridpoints=np.linspace(0.0, S, points), parametrizer="ParametrizeConstAccel")
        trajectory = instance.compute_trajectory(0.0, 0.0)
        if trajectory is not None:
            return float(trajectory.duration)
    return float("nan")


def random_limits(rng: np.random.Generator, machine, kind: str) -> FeedLimits:
    """Limits up to the drives', one in five tiny (a long path at 1 mm/s would take hours)."""
    linear = [axis for axis in machine.axes if axis.unit == "mm"]
    tiny = rng.random() < 0.2 and kind != "long"
    return FeedLimits(V_max=float(rng.uniform(0.5, 2.0) if tiny else rng.uniform(5.0, 300.0)),
                      A_max=min(a.acceleration for a in linear) * float(1e-3 if tiny else rng.uniform(0.05, 1.0)),
                      J_max=min(a.jerk for a in linear) * float(1e-3 if tiny else rng.uniform(0.05, 1.0)),
                      chord_error=[None, 1e-3][int(rng.integers(0, 2))], k_star=[None, 2.0][int(rng.integers(0, 2))])


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("kind", KINDS)
def test_random_toolpaths_never_raise_and_keep_the_limits(kind, seed):
    rng = np.random.default_rng(1000 * seed + KINDS.index(kind))
    spline, table, name = random_path(rng, kind)
    machine = load_machine(name)
    limits = random_limits(rng, machine, kind)
    result = schedule_toolpath(spline, None, machine, limits)
    check_planned(result)
    Ts = machine.sample_time
    _, s = result.profile.sample(Ts)
    assert s[-1] == table.length
    tangential = [x[0] for x in fd(s[:, None], Ts)]
    assert tangential[0] <= limits.V_max * TOLERANCE
    assert tangential[1] <= limits.A_max * TOLERANCE and tangential[2] <= limits.J_max * TOLERANCE
    drives = fd(axis_samples(spline, table, machine, s), Ts)
    for kind_, usage in zip(("velocity", "acceleration", "jerk"), drives):
        ratio = usage / np.asarray(machine.limits(kind_))
        assert ratio.max() <= TOLERANCE, f"{kind_}: {dict(zip(machine.axis_names, np.round(ratio, 4)))}"
    if name == "xy_table" and kind in ("smooth", "polyline", "spike") and limits.V_max > 5.0:
        optimum = toppra_time(spline, table, machine, limits, result.curve)
        assert result.duration >= 0.99 * optimum


def test_ladder_extends_itself_near_the_singularity():
    """The tool axis circling the vertical at a small tilt makes |dC/ds| so large that even the
    default ladder's 0.05 x (A_max, J_max) leaves the C drive no room somewhere (the flow-line
    finish of issue 14): the ladder extends below it and the profile keeps every drive's limit."""
    spline, table, name = circling_axis(length=10.0, tilt=0.1, turns=2.0)     # |dC/ds| ~ 1.3 rad/mm
    machine = load_machine(name)
    limits = FeedLimits(V_max=200.0, A_max=1000.0, J_max=1.0e4)
    curve = toolpath_constraint_curve(spline, None, machine, limits)
    assert len(curve.scales) > len(DEFAULT_SCALES)
    assert curve.scales[: len(DEFAULT_SCALES) - 1] == DEFAULT_SCALES[:-1] and curve.scales[-1] == 0.0
    extra = curve.scales[len(DEFAULT_SCALES) - 1:-1]
    assert np.allclose(np.diff(np.log(extra)), np.log(0.5))
    result = schedule_toolpath(spline, None, machine, limits)
    check_planned(result)
    assert min(seg.A for seg in result.profile.segments if seg.kind != "cruise") < 0.05 * limits.A_max
    _, s = result.profile.sample(machine.sample_time)
    for kind, usage in zip(("velocity", "acceleration", "jerk"), fd(axis_samples(spline, table, machine, s),
                                                                    machine.sample_time)):
        assert (usage / np.asarray(machine.limits(kind))).max() <= TOLERANCE, kind
    # Without the extension the planner says where and which option helps, without a traceback.
    fixed = FeedLimits(V_max=200.0, A_max=1000.0, J_max=1.0e4, auto_scales=False)
    with pytest.raises(InputError, match=r"at s = [0-9.]+ mm; let the ladder extend itself \(FeedLimits auto_scales"):
        schedule_toolpath(spline, None, machine, fixed)


def test_scale_bound_and_extension_by_hand():
    """One axis, |Q_s| = 2 /mm, a = 100, j = 1000; A_max = 100, J_max = 1000: the drive keeps room
    for scales below min(100 / (2 * 100), 1000 / (2 * 1000)) = 0.5; a ladder ending at 0.7 is
    halved down to 0.175 (twice below the bound), and a bound below MIN_AUTO_SCALE is refused."""
    axes = AxisLimits(("x",), np.array([50.0]), np.array([100.0]), np.array([1000.0]), units=("mm",))
    limits = FeedLimits(V_max=10.0, A_max=100.0, J_max=1000.0, scales=(1.0, 0.7, 0.0))
    Q_s = np.array([[2.0], [0.5], [0.0]])
    bound, axis = scale_bound(Q_s, axes, limits)
    np.testing.assert_allclose(bound, [0.5, 2.0, np.inf])
    assert axis.tolist() == [0, 0, -1]
    extended = extend_scales(limits, Q_s, np.array([0.0, 1.0, 2.0]), axes)
    assert extended.scales == (1.0, 0.7, 0.35, 0.175, 0.0)
    unchanged = dataclasses.replace(limits, auto_scales=False)
    assert extend_scales(unchanged, Q_s, np.zeros(3), axes) is unchanged
    with pytest.raises(LimitError, match=r"at s = 1 mm: axis 'x' .*lower A_max / J_max \(--amax / --jmax\)"):
        extend_scales(limits, np.array([[0.0], [1.0 / MIN_AUTO_SCALE]]), np.array([0.0, 1.0]), axes)
