"""Feed scheduling (thesis Sec. 4.4-4.5): constraint curve, limited-jerk transitions, the
multi-segment planner and the resulting :class:`FeedProfile`.

    curve = drive_constraint_curve(s, Q_s, Q_ss, Q_sss, kappa, AxisLimits.from_machine(m), FeedLimits(...))
    result = FeedScheduler(profile="limited-jerk").plan(curve)
    result.status, result.profile.duration, result.profile.s(t)

Names are exported lazily (nurbs_cnc.core._lazy), for start-up time: a node declares its
parameters from the light modules here (the settings) and imports scipy at its first request.
"""
from __future__ import annotations

from nurbs_cnc.core._lazy import lazy_exports

__all__ = lazy_exports(globals(), {
    "constraints": ("CONSTRAINTS", "AxisLimits", "ConstraintCurve", "drive_constraint_curve", "geometric_limits"),
    "limits": ("DEFAULT_SCALES", "FeedLimits", "SHAPES"),
    "limited_jerk": ("Transition", "reachable_feed", "transition_duration", "transition_length", "transition_phases"),
    "planner": ("FeedScheduler", "Plateau", "ScheduleResult", "ScheduleStatus"),
    "profile": ("FeedProfile", "Segment"),
})
