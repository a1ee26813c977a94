"""Feed hold: stop along the path with the jerk limit, and resume from rest (Sec. 4.5 pieces).

A run's displacement is a :class:`FeedTimeline`: consecutive entries (t0, profile, s0, offset)
with s(t) = s0 + profile.s(t - t0 + offset) on [t0, next t0) (offset: where in its own time the
profile joins, see nurbs_cnc.pipeline.feed_override). The planned schedule is its only entry; a hold
appends a stop, a resume the re-planned remainder:

* :func:`plan_hold` - from the first time t >= t_h at which the tangential acceleration is zero
  (t_h itself in a cruise, else the end of the running transition: Eq. 4.79-4.83 transitions
  start and end at a = 0), a limited-jerk transition f -> 0 (feed core, Transition) whose
  length must fit before the end of the path;
* :func:`plan_resume` - from rest at s_stop, the feed core's planner on the constraint curve
  of the remaining path [s_stop, S] (FeedScheduler on a sliced ConstraintCurve).

Changes apply from a sample the interpolator has not sent yet, so nothing already executed moves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import ConstraintCurve, FeedProfile, FeedScheduler, Transition
from nurbs_cnc.core.feed.profile import profile_from_pieces

__all__ = ["FeedTimeline", "HoldPlan", "plan_hold", "plan_resume", "remaining_curve", "sample_count", "shift_pieces",
           "zero_acceleration"]


@dataclass(frozen=True)
class _Entry:
    t0: float
    profile: FeedProfile
    s0: float
    offset: float = 0.0


class FeedTimeline:
    """Piecewise s(t) of a run (see the module docstring); duck-types FeedProfile's s / evaluate /
    duration / length for the ReferenceStage."""

    def __init__(self, entries, length: float, open_ended: bool = False):
        self.entries = tuple(entries)
        self.length = float(length)
        self.open_ended = bool(open_ended)       # held: no end time yet

    @classmethod
    def of(cls, profile: FeedProfile) -> "FeedTimeline":
        return cls([_Entry(0.0, profile, 0.0)], profile.length)

    @property
    def duration(self) -> float:
        last = self.entries[-1]
        return last.t0 + last.profile.duration - last.offset

    def then(self, t0: float, profile: FeedProfile, s0: float, open_ended: bool = False,
             offset: float = 0.0) -> "FeedTimeline":
        kept = [e for e in self.entries if e.t0 < t0]
        return FeedTimeline(kept + [_Entry(float(t0), profile, float(s0), float(offset))], self.length, open_ended)

    def _split(self, t: np.ndarray):
        starts = np.array([e.t0 for e in self.entries])
        return np.searchsorted(starts, t, side="right") - 1

    def evaluate(self, t, order: int = 3) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        out = np.zeros((order + 1, flat.size))
        which = self._split(flat)
        for i, e in enumerate(self.entries):
            mask = which == i
            if mask.any():
                values = e.profile.evaluate(flat[mask] - e.t0 + e.offset, order)
                values[0] += e.s0
                out[:, mask] = values
        out[0] = np.minimum(out[0], self.length)
        return out.reshape((order + 1,) + t.shape)

    def s(self, t):
        return self.evaluate(t, 0)[0]

    def entry_at(self, t: float) -> _Entry:
        return self.entries[int(self._split(np.array([t]))[0])]


@dataclass(frozen=True)
class HoldPlan:
    """Outcome of plan_hold / plan_resume: ``timeline`` (None when refused), ``reason``, the
    time the stop begins / the tool rests from (``t_stop``) and ``s_stop`` [mm]."""

    timeline: FeedTimeline | None
    reason: str = ""
    t_start: float = 0.0
    t_stop: float = 0.0
    s_stop: float = 0.0


def plan_hold(timeline: FeedTimeline, t_h: float, A: float, J: float, shape: str = "limited-jerk") -> HoldPlan:
    """Stop with |a| <= A, |j| <= J from the first zero-acceleration instant at or after t_h [s]."""
    found = zero_acceleration(timeline, t_h)
    if found is None:
        return HoldPlan(None, "the tool is already at rest")
    t_c, s_c, f_c = found
    if f_c <= 1e-9:
        return HoldPlan(None, "the tool is already stopping at the end of the path")
    stop = Transition(f_c, 0.0, A, J, shape, s0=s_c)
    s_stop = s_c + stop.length
    if s_stop >= timeline.length:
        return HoldPlan(None, f"the path ends within the stopping distance ({stop.length:.3f} mm from "
                              f"s = {s_c:.3f} mm); the run stops at its end")
    # local displacement from 0; past its end the stop profile rests at its length (s_stop - s_c)
    decel = profile_from_pieces(shift_pieces(stop.pieces(), -s_c), stop.length, shape)
    held = timeline.then(t_c, decel, s_c, open_ended=True)
    return HoldPlan(held, "", t_c, t_c + decel.duration, s_stop)


def zero_acceleration(timeline: FeedTimeline, t: float) -> tuple[float, float, float] | None:
    """(t_c, s_c, f_c): the first instant at or after t [s] at which the tangential acceleration
    is zero (t itself in a cruise, else the end of the running transition: Eq. 4.79-4.83
    transitions start and end at a = 0), its displacement [mm] and feed [mm/s]; None once the
    timeline's last profile has ended."""
    entry = timeline.entry_at(t)
    tau = t - entry.t0 + entry.offset
    profile = entry.profile
    if tau >= profile.duration:
        return None
    tau_c = tau if profile.segments else profile.duration      # no segment table: one transition
    for seg in profile.segments:
        if seg.t0 <= tau < seg.t1 and seg.kind != "cruise":
            tau_c = seg.t1
            break
    s_c, f_c = (float(v) for v in profile.evaluate(np.array([tau_c]), 1)[:, 0])
    return entry.t0 + tau_c - entry.offset, s_c + entry.s0, f_c


def shift_pieces(pieces, ds: float):
    """Polynomial pieces (duration, coefficients) with ds added to their displacement."""
    out = []
    for duration, c in pieces:
        c = np.array(c, dtype=float)
        c[0] += ds
        out.append((duration, c))
    return out


def remaining_curve(curve: ConstraintCurve, s_stop: float) -> ConstraintCurve:
    """The constraint curve of [s_stop, S], shifted to start at 0 (conservative at the cut)."""
    s = curve.s
    if not 0.0 <= s_stop < s[-1]:
        raise InputError(f"s_stop = {s_stop!r} mm is outside [0, {s[-1]!r}) mm")
    i = int(np.searchsorted(s, s_stop, side="right"))     # first grid point beyond s_stop
    lo = max(i - 1, 0)
    keep = slice(i, None)
    grid = np.concatenate(([0.0], s[keep] - s_stop))
    first = i                                              # curve index of grid[1]
    if grid.size > 1 and grid[1] <= 0.0:
        grid, keep, first = grid[1:], slice(i + 1, None), i + 1
    # A program's later rests stay rests (their indices shift with the cut).
    stops = curve.stops[curve.stops >= first] - first + 1
    stops = stops[(stops > 0) & (stops < grid.size - 1)]
    feed = np.concatenate(([min(curve.feed[lo], curve.feed[min(i, s.size - 1)])], curve.feed[keep]))
    ladder = np.concatenate((np.minimum(curve.ladder[:, lo], curve.ladder[:, min(i, s.size - 1)])[:, None],
                             curve.ladder[:, keep]), axis=1)
    return ConstraintCurve(grid, feed, curve.A_max, curve.J_max, scales=curve.scales, ladder=ladder,
                           axis_names=curve.axis_names, Ts=curve.Ts, stops=stops)


def plan_resume(timeline: FeedTimeline, t_r: float, curve: ConstraintCurve, s_stop: float,
                shape: str = "limited-jerk") -> HoldPlan:
    """From rest at s_stop [mm] at time t_r [s], the re-planned rest of the path."""
    if not timeline.open_ended:
        return HoldPlan(None, "the run is not held")
    here = float(timeline.s(np.array([t_r]))[0])
    if abs(here - s_stop) > 1e-9 * max(1.0, s_stop) or \
            abs(float(timeline.evaluate(np.array([t_r]), 1)[1, 0])) > 1e-9:
        return HoldPlan(None, "the tool is still decelerating; resume once it has stopped")
    result = FeedScheduler(profile=shape).plan(remaining_curve(curve, s_stop))
    rest = result.profile
    resumed = timeline.then(t_r, rest, s_stop)
    return HoldPlan(FeedTimeline(resumed.entries, timeline.length), "", t_r, t_r + rest.duration, s_stop)


def sample_count(timeline: FeedTimeline, sample_time: float, settle_samples: int) -> int:
    """N of a run whose timeline ends (not open-ended)."""
    return int(math.ceil(timeline.duration / sample_time - 1e-9)) + 1 + settle_samples
