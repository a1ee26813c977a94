"""The feed constraint curve a run was planned under (Fig. 4.16), rebuilt from its documents.

The feed-profile document keeps the tangential limits it was planned with and the toolpath
document the geometry; the feed core rebuilds the same curve from them
(:func:`nurbs_cnc.pipeline.program.feed_constraint_curve`).
"""
from __future__ import annotations

from nurbs_cnc.analysis.data import RunData
from nurbs_cnc.core.errors import NurbsCncError
from nurbs_cnc.core.feed import FeedLimits
from nurbs_cnc.pipeline.program import feed_constraint_curve

__all__ = ["constraint_curve_of"]


def constraint_curve_of(data: RunData):
    """(ConstraintCurve or None, note or None) for ``data``'s toolpath, feed limits and machine."""
    if data.toolpath is None or data.feed is None or not data.feed.limits:
        return None, "constraint curve not drawn: the run carries no toolpath or no feed limits"
    if data.program is not None:
        return None, ("constraint curve not drawn for a part program (one curve per segment); the program "
                      "figure shows the segments and the feed figure the planned feed")
    limits = dict(data.feed.limits)
    try:
        feed_limits = FeedLimits(V_max=limits["V_max"], A_max=limits["A_max"], J_max=limits["J_max"],
                                 chord_error=limits.get("chord_error"), Ts=limits.get("Ts", data.sample_time),
                                 k_star=limits.get("k_star"), scales=tuple(limits.get("scales") or (1.0,)))
        branch = str(data.config.get("branch") or _state_value(data, "branch") or "auto")
        return feed_constraint_curve(data.toolpath, data.machine, feed_limits, branch=branch), None
    except (KeyError, NurbsCncError) as error:
        return None, f"constraint curve not drawn: {error}"


def _state_value(data: RunData, key: str):
    for state in data.run_states.values():
        if key in state:
            return state[key]
    return None
