"""Multi-segment planner (Sec. 4.5) on synthetic constraint curves: steps, dips, notches that force
backtracking, a very low minimum near the end; rest-to-rest cases against ruckig."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import ConstraintCurve, FeedScheduler, ScheduleStatus, Transition

from .conftest import accel_lower_bound, check_planned

ruckig = pytest.importorskip("ruckig")

A, J = 4905.0, 5.0e4              # fan feed study (Sec. 4.7)
SHAPES = ["limited-jerk", "smooth"]


def grid(S=300.0, n=3001):
    return np.linspace(0.0, S, n)


def steps_curve():
    s = grid()
    feed = np.select([s < 60, s < 120, s < 200, s < 250], [100.0, 30.0, 200.0, 60.0], 150.0)
    return ConstraintCurve.from_feed(s, feed, A, J)


def dips_curve():
    s = grid()
    feed = 180.0 - 150.0 * np.exp(-((s - 80) / 6) ** 2) - 100.0 * np.exp(-((s - 200) / 15) ** 2)
    return ConstraintCurve.from_feed(s, feed + 5.0 * np.sin(s), A, J)


def notch_curve():
    """A short descending staircase right before a deep narrow notch: no step is long enough to
    decelerate into the next, so the decelerations back-track through the staircase."""
    s = grid(200.0, 4001)
    feed = np.full(s.size, 200.0)
    for k, level in enumerate([180.0, 160.0, 140.0, 120.0]):
        feed[(s >= 50 + 1.5 * k) & (s < 51.5 + 1.5 * k)] = level
    feed[(s >= 56.0) & (s <= 56.5)] = 5.0
    feed[(s >= 120.0) & (s <= 120.1)] = 10.0             # a second, isolated notch
    return ConstraintCurve.from_feed(s, feed, A, J)


def low_end_curve():
    s = grid(150.0, 3001)
    feed = np.full(s.size, 200.0)
    feed[(s >= 147.0) & (s <= 147.1)] = 2.0
    return ConstraintCurve.from_feed(s, feed, A, J)


def rough_curve():
    rng = np.random.default_rng(5)
    s = grid(100.0, 2001)
    return ConstraintCurve.from_feed(s, 20.0 + 180.0 * rng.random(s.size) ** 2, A, J)


CURVES = {"steps": steps_curve, "dips": dips_curve, "notches": notch_curve, "low_end": low_end_curve,
          "rough": rough_curve}


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("name", CURVES)
def test_profile_respects_curve_and_bounds(name, shape):
    curve = CURVES[name]()
    result = FeedScheduler(shape).plan(curve)
    check_planned(result)
    assert result.status is ScheduleStatus.OK
    # Physics: nothing under the envelope with |a| <= A_max is faster than the forward/backward bound.
    bound = accel_lower_bound(curve)
    assert result.duration >= bound
    assert result.duration <= 2.5 * bound
    # Plateau feeds never exceed the curve's minimum over their stretch.
    for p in result.plateaus:
        inside = (curve.s >= p.s0) & (curve.s <= p.s1)
        assert p.feed <= curve.feed[inside].min() * (1 + 1e-12)


def test_notches_force_backtracking():
    curve = notch_curve()
    result = FeedScheduler(level_ratio=1.05).plan(curve)
    check_planned(result)
    assert result.backtracks >= 3
    # Where the staircase was, the profile is already decelerating: it is below the curve's steps.
    t = np.linspace(0, result.duration, 200001)
    s, f = result.profile.evaluate(t, 1)[:2]
    stair = (s >= 50.0) & (s < 56.0)
    assert np.all(f[stair] < curve.feed_at(s[stair]))
    notch = (s >= 56.0) & (s <= 56.5)
    assert f[notch].max() <= 5.0 * (1 + 1e-9)


def test_low_minimum_near_the_end():
    curve = low_end_curve()
    result = FeedScheduler().plan(curve)
    dense = check_planned(result)
    near = (dense["s"] >= 147.0) & (dense["s"] <= 147.1)
    assert dense["f"][near].max() <= 2.0 * (1 + 1e-9)
    # It re-accelerates after the minimum only as far as the remaining 2.9 mm allow, then stops.
    after = dense["s"] > 147.1
    assert dense["f"][after].max() < 60.0


def ruckig_rest_to_rest(S, v_max, A, J):
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [S], [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v_max], [A], [J]
    traj = ruckig.Trajectory(1)
    assert ruckig.Ruckig(1).calculate(inp, traj) in (ruckig.Result.Working, ruckig.Result.Finished)
    return traj.duration


@pytest.mark.parametrize("S,v", [(300.0, 200.0), (20.0, 200.0), (2.0, 200.0), (0.05, 200.0), (100.0, 400.0)])
def test_constant_curve_is_ruckig_rest_to_rest(S, v):
    """A constant limit: one plateau, accelerate / cruise / decelerate - the time-optimal jerk-limited
    rest-to-rest motion, also when the path is too short to reach the limit."""
    curve = ConstraintCurve.from_feed(np.linspace(0.0, S, 501), np.full(501, v), A, J)
    result = FeedScheduler().plan(curve)
    check_planned(result)
    assert len(result.plateaus) == 1
    assert result.duration == pytest.approx(ruckig_rest_to_rest(S, v, A, J), rel=1e-9)


def test_smooth_profile_is_slower_but_same_guarantees():
    curve = dips_curve()
    lj = FeedScheduler("limited-jerk").plan(curve)
    smooth = FeedScheduler("smooth").plan(curve)
    check_planned(smooth)
    assert smooth.profile.shape == "smooth"
    assert lj.duration < smooth.duration < 1.25 * lj.duration


def test_ladder_scales_per_plateau():
    """With a ladder, transitions keep under the row of their scale and cruise-only plateaus host none."""
    s = grid(200.0, 2001)
    cruise = 150.0 + 40.0 * np.cos(s / 9.0)
    ladder = np.vstack([0.35 * cruise, 0.7 * cruise, 0.9 * cruise, cruise])
    curve = ConstraintCurve(s, cruise, A, J, scales=(1.0, 0.5, 0.2, 0.0), ladder=ladder)
    result = FeedScheduler().plan(curve)
    check_planned(result)
    used = {p.scale for p in result.plateaus}
    assert len(used) >= 2
    for p in result.plateaus:
        if p.scale == 0.0:
            moving = [seg for seg in result.profile.segments if seg.kind != "cruise"
                      and seg.s0 >= p.s0 - 1e-9 and seg.s1 <= p.s1 + 1e-9]
            assert not moving
    # The ladder lets plateaus that host little climb above the scale-1 row.
    thesis = FeedScheduler().plan(ConstraintCurve.from_feed(s, ladder[0], A, J))
    assert result.duration < 0.75 * thesis.duration


def test_transitions_are_the_closed_forms():
    result = FeedScheduler().plan(steps_curve())
    for seg in result.profile.segments:
        if seg.kind == "cruise":
            continue
        tr = Transition(min(seg.f0, seg.f1), max(seg.f0, seg.f1), seg.A, seg.J)
        assert seg.t1 - seg.t0 == pytest.approx(tr.duration, rel=1e-9, abs=1e-12)
        assert seg.s1 - seg.s0 == pytest.approx(tr.length, rel=1e-9, abs=1e-9)


def test_bad_planner_input():
    with pytest.raises(InputError, match="profile"):
        FeedScheduler("bang-bang")
    with pytest.raises(InputError, match="level_ratio"):
        FeedScheduler(level_ratio=1.0)
    with pytest.raises(InputError, match="ConstraintCurve"):
        FeedScheduler().plan(np.ones(10))
    s = np.linspace(0.0, 1000.0, 11)
    with pytest.raises(InputError, match="too small to move"):
        FeedScheduler().plan(ConstraintCurve.from_feed(s, np.full(11, 1e-9), A, J))
    curve = ConstraintCurve(s, np.full(11, 100.0), A, J, scales=(1.0, 0.0),
                            ladder=np.vstack([np.where(s == 500.0, 0.0, 80.0), np.full(11, 100.0)]))
    with pytest.raises(InputError, match="s = 500 mm"):
        FeedScheduler().plan(curve)
