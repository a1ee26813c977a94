"""The operator's feed override and program abort, as re-plans of a run's :class:`FeedTimeline`.

* :func:`plan_abort` - a controlled stop along the path with the jerk limit (the feed hold's stop,
  :func:`nurbs_cnc.pipeline.feed_hold.plan_hold`) after which the run ends: the timeline is closed
  at the rest instead of held open.
* :func:`plan_override` - the rest of the path re-planned under the constraint curve of the run's
  limits with the feed limit V_max scaled by the override (0-200 %: the drives' velocity,
  acceleration and jerk limits, the curvature and chord rules stay as they are, so 150 % goes
  faster only where V_max was the binding limit). The change starts at the first zero-acceleration
  instant t_c at or after the first sample not yet sent (as a hold does), at the feed f_c the tool
  has there, and the feed core plans the rest without a stop:

  1. where the new envelope is below f_c (a lower override), a limited-jerk transition
     f_c -> f_d with the gentlest bounds of the schedule (those the drives follow anywhere on
     the path, as a hold's stop uses) brings the feed under it first, and must stay under the
     envelope of the limits in force while it runs;
  2. from s_d at feed f_d (a = 0), the planner (:class:`nurbs_cnc.core.feed.FeedScheduler`, which
     plans from rest) runs on the remaining curve with a virtual lead-in of the length a
     transition 0 -> f_d needs, whose envelope is f_d: it reaches f_d and cruises into the real
     path, and the timeline joins that plan where it leaves the lead-in (continuous s, f, a = 0).
     When the plan does not pass the join at f_d (the path ahead asks for less, right there), the
     override is refused with the reason and applies at the operator's next try.

An override of 0 is a feed hold (the interpolator holds; a later override > 0 resumes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import ConstraintCurve, FeedScheduler, Transition
from nurbs_cnc.core.feed.profile import profile_from_pieces
from nurbs_cnc.pipeline.feed_hold import (FeedTimeline, HoldPlan, plan_hold, remaining_curve, shift_pieces,
                                         zero_acceleration)

__all__ = ["MAX_OVERRIDE", "OverridePlan", "plan_abort", "plan_override", "scaled_limits"]

#: the largest feed override (a fraction: 2.0 = 200 %)
MAX_OVERRIDE = 2.0
_LEAD_IN = 1.05          # the lead-in is this much longer than the transition 0 -> f_d needs
_JOIN_FEED_TOL = 1e-6    # relative: the plan passes the join at f_d within this
_TRIES, _BACK_OFF = 6, 0.98   # a join the path ahead does not allow is tried again 2 % slower


def scaled_limits(limits: dict, override: float) -> dict:
    """The feed document's ``limits`` with V_max scaled by ``override`` (0 < override <= 2)."""
    check_override(override)
    out = dict(limits)
    out["V_max"] = float(limits["V_max"]) * override
    return out


def check_override(override: float) -> None:
    if not (isinstance(override, (int, float)) and math.isfinite(override) and 0.0 <= override <= MAX_OVERRIDE):
        raise InputError(f"feed override must be in [0, {MAX_OVERRIDE:g}] (0-{100 * MAX_OVERRIDE:g} %), "
                         f"got {override!r}")


def plan_abort(timeline: FeedTimeline, t_a: float, A: float, J: float, shape: str = "limited-jerk",
               ) -> HoldPlan:
    """A controlled stop from the first zero-acceleration instant at or after t_a [s] (|a| <= A,
    |j| <= J), the run's timeline closed at the rest. A held run (at rest or stopping) is closed
    where its stop ends. ``reason`` says why there is nothing to stop (the timeline is then None)."""
    if timeline.open_ended:
        last = timeline.entries[-1]
        closed = FeedTimeline(timeline.entries, timeline.length)
        s_stop = last.s0 + last.profile.length
        return HoldPlan(closed, "", last.t0, closed.duration, s_stop)
    plan = plan_hold(timeline, t_a, A, J, shape)
    if plan.timeline is None:
        return plan
    return HoldPlan(FeedTimeline(plan.timeline.entries, timeline.length), "", plan.t_start, plan.t_stop,
                    plan.s_stop)


@dataclass(frozen=True)
class OverridePlan:
    """Outcome of :func:`plan_override`: ``timeline`` (None when refused, with the ``reason``),
    the join time ``t_join`` [s] and displacement ``s_join`` [mm] from which the new plan runs."""

    timeline: FeedTimeline | None
    reason: str = ""
    t_start: float = 0.0
    t_join: float = 0.0
    s_join: float = 0.0


def plan_override(timeline: FeedTimeline, t_o: float, curve: ConstraintCurve, current: ConstraintCurve,
                  A: float, J: float, shape: str = "limited-jerk") -> OverridePlan:
    """The rest of the path under ``curve`` (the new override's constraint curve) from the first
    zero-acceleration instant at or after t_o [s]; ``current`` is the curve of the limits in force
    (a slow-down must stay under it), A, J the gentlest transition bounds [mm/s^2, mm/s^3]."""
    if timeline.open_ended:
        return OverridePlan(None, "the feed is held; the override applies when it resumes")
    found = zero_acceleration(timeline, t_o)
    if found is None:
        return OverridePlan(None, "the tool is already at rest")
    t_c, s_c, f_c = found
    if f_c <= 1e-9:
        return OverridePlan(None, "the tool is at rest at the end of the path")
    if s_c >= timeline.length - 1e-9:
        return OverridePlan(None, "the path ends here")
    base = FeedTimeline(timeline.entries, timeline.length)
    target = min(f_c, _envelope_at(curve, s_c))
    for _ in range(_TRIES):
        entries, t_s, s_s, f_s = base, t_c, s_c, f_c
        if f_c > target * (1.0 + _JOIN_FEED_TOL):
            slow = _slow_down(curve, current, s_c, f_c, target, A, J, shape)
            if isinstance(slow, str):
                return OverridePlan(None, slow)
            profile, f_s = slow
            entries = base.then(t_c, profile, s_c)
            t_s, s_s = t_c + profile.duration, s_c + profile.length
            if s_s >= timeline.length - 1e-9:
                return OverridePlan(None, "the path ends within the slow-down; the run finishes at the feed it has")
        joined = _join(curve, s_s, f_s, shape)
        if isinstance(joined, str):
            return OverridePlan(None, joined)
        plan, offset, f_join = joined
        if f_join >= f_s * (1.0 - _JOIN_FEED_TOL):
            out = entries.then(t_s, plan, s_s - _lead_in_length(curve, f_s, shape), offset=offset)
            return OverridePlan(FeedTimeline(out.entries, timeline.length), "", t_c, t_s, s_s)
        target = min(f_s, f_join) * _BACK_OFF      # the path right ahead asks for less: slow down more first
    return OverridePlan(None, f"the path right ahead asks for less than the {f_c:.4g} mm/s the tool has; "
                              "the override applies a moment later")


def _envelope_at(curve: ConstraintCurve, s: float) -> float:
    """The envelope on the cell of ``curve`` holding s (the planner keeps min of its two ends)."""
    i = int(np.clip(np.searchsorted(curve.s, s, side="right") - 1, 0, curve.s.size - 2))
    return float(min(curve.feed[i], curve.feed[i + 1]))


def _slow_down(curve, current, s_c, f_c, target, A, J, shape):
    """(profile, f_d) of the transition f_c -> f_d <= target that brings the feed under ``curve``'s
    envelope over the whole transition, or the reason it cannot be done here."""
    f_d = target
    for _ in range(8):                        # the envelope over the transition's own span
        stop = Transition(f_c, f_d, A, J, shape, s0=s_c)
        lo, hi = np.searchsorted(curve.s, [s_c, s_c + stop.length])
        lowest = float(curve.feed[max(lo - 1, 0):min(hi + 1, curve.s.size)].min())
        if lowest >= f_d * (1.0 - 1e-12):
            break
        f_d = lowest
    else:
        return "the path ahead keeps asking for less; try again in a moment"
    lo, hi = np.searchsorted(current.s, [s_c, s_c + stop.length])
    allowed = float(current.feed[max(lo - 1, 0):min(hi + 1, current.s.size)].min())
    if f_c > allowed * (1.0 + 1e-9):
        return "the slow-down would pass a tighter stretch of the path too fast here; try again in a moment"
    return profile_from_pieces(shift_pieces(stop.pieces(), -s_c), stop.length, shape), f_d


def _lead_in_length(curve: ConstraintCurve, f_s: float, shape: str) -> float:
    return _LEAD_IN * Transition(0.0, f_s, curve.A_max, curve.J_max, shape).length


def _join(curve: ConstraintCurve, s_s: float, f_s: float, shape: str):
    """(plan, offset, f): the feed core's plan of the rest [s_s, S] behind a virtual lead-in that
    reaches f_s, the plan's time at which it leaves the lead-in and its feed there (below f_s
    when the path right ahead asks for less); or the reason the re-plan failed."""
    rest = remaining_curve(curve, s_s)
    lead = _lead_in_length(curve, f_s, shape)
    grid = np.concatenate((np.linspace(0.0, lead, 9), lead + rest.s[1:]))
    feed = np.concatenate((np.full(9, f_s), rest.feed[1:]))
    feed[8] = min(f_s, rest.feed[0])
    ladder = np.concatenate((np.full((rest.ladder.shape[0], 9), f_s), rest.ladder[:, 1:]), axis=1)
    ladder[:, 8] = np.minimum(f_s, rest.ladder[:, 0])
    joined = ConstraintCurve(grid, feed, curve.A_max, curve.J_max, scales=rest.scales, ladder=ladder,
                             axis_names=rest.axis_names, Ts=rest.Ts, stops=rest.stops + 8)
    try:
        plan = FeedScheduler(profile=shape).plan(joined).profile
    except InputError as error:
        return f"the re-plan failed: {error}"
    offset = _time_at(plan, lead)
    s, f, a = (float(v) for v in plan.evaluate(np.array([offset]), 2)[:, 0])
    if abs(f - f_s) <= _JOIN_FEED_TOL * max(f_s, 1.0) and abs(a) > 1e-6 * max(curve.A_max, 1.0):
        return "the re-plan does not join the running feed at zero acceleration"
    return plan, offset, f


def _time_at(profile, s_target: float) -> float:
    """The time at which the (non-decreasing) profile reaches s_target, by bisection."""
    lo, hi = 0.0, profile.duration
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if float(profile.s(np.array([mid]))[0]) < s_target:
            lo = mid
        else:
            hi = mid
    return hi
