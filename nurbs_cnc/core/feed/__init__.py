"""Feed scheduling (thesis Sec. 4.4-4.5): constraint curve, limited-jerk transitions, the
multi-segment planner and the resulting :class:`FeedProfile`.

    curve = drive_constraint_curve(s, Q_s, Q_ss, Q_sss, kappa, AxisLimits.from_machine(m), FeedLimits(...))
    result = FeedScheduler(profile="limited-jerk").plan(curve)
    result.status, result.profile.duration, result.profile.s(t)
"""
from nurbs_cnc.core.feed.constraints import (
    CONSTRAINTS, DEFAULT_SCALES, AxisLimits, ConstraintCurve, FeedLimits, drive_constraint_curve, geometric_limits,
)
from nurbs_cnc.core.feed.limited_jerk import (
    SHAPES, Transition, reachable_feed, transition_duration, transition_length, transition_phases,
)
from nurbs_cnc.core.feed.planner import FeedScheduler, Plateau, ScheduleResult, ScheduleStatus
from nurbs_cnc.core.feed.profile import FeedProfile, Segment

__all__ = [
    "CONSTRAINTS", "DEFAULT_SCALES", "SHAPES", "AxisLimits", "ConstraintCurve", "FeedLimits", "FeedProfile", "FeedScheduler",
    "Plateau", "ScheduleResult", "ScheduleStatus", "Segment", "Transition", "drive_constraint_curve",
    "geometric_limits", "reachable_feed", "transition_duration", "transition_length", "transition_phases",
]
