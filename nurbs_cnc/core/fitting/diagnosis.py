"""Why a fit missed, in words a machinist can act on: where (data point, arc length), which check
limits it, and which option to change, with a value to try.

``diagnose(problem, best, reason) -> (text, where)``: ``where`` goes into the fit report
(``FitReport.where``), ``text`` into its message. The CLI adds the file line of the point.
"""
from __future__ import annotations

import numpy as np

__all__ = ["diagnose"]

_NEAR = 2          # rows either side of the worst place that count as "at" a corner
_START_ROWS = 10   # rows from an end within which an end condition is suspected


def _worst(problem, best):
    """(row, measure, value, allowed) of the largest normalized violation of the best pass."""
    candidates = []
    if problem.tol_position is not None:
        k = int(np.argmax(best.e))
        candidates.append((best.e[k] / problem.tol_position, k, "point error", best.e[k], problem.tol_position, "mm"))
    if best.theta is not None and problem.tol_orientation is not None:
        k = int(np.argmax(best.theta))
        candidates.append((best.theta[k] / problem.tol_orientation, k, "tool-axis error", best.theta[k],
                           problem.tol_orientation, "rad"))
    d = best.deviation
    if d is not None and d.span_violation.size:
        k = int(np.argmax(d.span_violation))
        kind = "deviation between points" if d.span_worst_kind[k] == 0 else "tool-axis deviation between points"
        allowed = (problem.tol_position + problem.polyline.allowance[k] if d.span_worst_kind[k] == 0
                   else problem.tol_orientation + problem.polyline.axis_allowance[k])
        candidates.append((d.span_violation[k], k, kind, d.span_violation[k] * allowed, allowed,
                           "mm" if d.span_worst_kind[k] == 0 else "rad"))
    if best.Q is not None and problem.tol_chord is not None:
        k = int(np.argmax(best.Q))
        candidates.append((best.Q.sum() / problem.tol_chord, k, "chord-error sum", best.Q.sum(), problem.tol_chord, ""))
    if not candidates:
        return None
    ratio, row, measure, value, allowed, unit = max(candidates, key=lambda c: c[0])
    return int(row), measure, float(value), float(allowed), unit


def _hint(problem, best, row: int, measure: str, allowed: float, reason: str) -> str:
    poly = problem.polyline
    corners = poly.corners[np.abs(poly.corners - row) <= _NEAR]
    if corners.size:
        c = int(corners[np.argmin(np.abs(corners - row))])
        return (f"the program turns {np.degrees(poly.turn[c]):.0f} deg at point {poly.data_point_of(c)}: a sharp "
                f"corner that a smooth curve cannot follow within the tolerance; split the program there (a "
                f"program reader that segments at corners does) or raise --tol-position (e.g. "
                f"{2 * problem.tol_position:g})")
    rows = poly.points.shape[0]
    w = problem.weights
    near_interpolation = best.lower.n_control_points >= 0.75 * rows
    if near_interpolation and (w.alpha > 0 or w.beta > 0):
        if not problem.scale_free:
            return (f"with {best.lower.n_control_points} control points for {rows} points the weights hold it "
                    f"(Eq. 3.66 as printed: the jerk term grows with the path length^5): use --weighting scale_free, "
                    f"or try --alpha {w.alpha / 100:g}" + (f" and --beta {w.beta / 100:g}" if w.beta else ""))
        return (f"with {best.lower.n_control_points} control points for {rows} points the jerk and chord weights "
                f"hold it: try --alpha {w.alpha / 100:g}" + (f" --beta {w.beta / 100:g}" if w.beta else ""))
    if problem.start_order > 0 and row < _START_ROWS:
        return (f"the start's derivatives estimated from the first points (--start-continuity "
                f"{problem.start_order}) pull the fit off: try --start-continuity 0")
    if problem.end_order > 0 and not problem.closed and row >= rows - 1 - _START_ROWS:
        return "the end tangent estimated from the last points pulls the fit off: drop --end-tangent"
    if reason == "cap":
        return (f"raise --max-control-points (now {problem.max_control_points}) or --tol-position (e.g. "
                f"{2 * problem.tol_position:g})" if measure != "tool-axis error" else
                f"raise --max-control-points (now {problem.max_control_points}) or --tol-orientation (e.g. "
                f"{2 * problem.tol_orientation:g})")
    option = "--tol-orientation" if "tool-axis" in measure else "--tol-position"
    return f"the data are not smooth enough there at this tolerance: raise {option} (e.g. {2 * allowed:g})"


def diagnose(problem, best, reason: str) -> tuple[str, dict | None]:
    """Text and a JSON-ready location of the worst place of ``best`` (a pass of the tolerance
    loop); ``reason`` is 'cap', 'stalled' or 'cancelled'."""
    found = _worst(problem, best)
    if found is None:
        return "", None
    row, measure, value, allowed, unit = found
    poly = problem.polyline
    point = poly.data_point_of(row)
    s = float(poly.arc_length()[row])
    where = {"point": point, "row": row, "s_mm": s, "measure": measure, "value": value, "allowed": allowed}
    text = (f"at point {point} (s = {s:.6g} mm along the path) the {measure} is {value:.4g} {unit} against "
            f"{allowed:.4g} {unit} allowed; {_hint(problem, best, row, measure, allowed, reason)}")
    return text, where
