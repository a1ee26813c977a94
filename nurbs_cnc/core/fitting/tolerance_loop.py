"""The tolerance loop of the double-spline fit (thesis Fig. 3.9, Sec. 3.4.1).

    chord-length parameters (Eq. 3.31-3.32), n + 1 = floor((M + 1)/20) + 1 control points,
    averaged knots (Eq. 3.33-3.35)
    repeat:
        fit the lower spline (one KKT solve, Eq. 3.46 / 3.66)
        correct the parameters by point projection (Eq. 3.48-3.53) -> point errors e_k
        chord errors Q_ek (Eq. 3.55-3.59)
        once the lower spline holds e_max and Q_max: fit the upper spline on the same knots and
        parameters (Eq. 3.47) -> e_theta_k (Eq. 3.54)
        stop when max e_k <= e_max, sum Q_ek <= Q_max and max e_theta_k <= e_theta_max
        else insert a node at the worst point (Eq. 3.24-3.28) and go on, up to the control-point cap

Which point is "worst" when several tolerances fail: every location gets a normalized violation,
e_k / e_max, e_theta_k / e_theta_max at u_bar_k, and Q_ek / (Q_max du_k) at the middle of chord k
(the chord tolerance spread over the parameter range); the largest decides. The thesis inserts one
node per pass; from 100 control points on, up to 10 % more are inserted per pass (the worst
points, kept a few knot spans apart), so a 100k-point file needs tens of passes, not thousands;
see ``FitProblem.insertions``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting.chord_error import chord_errors
from nurbs_cnc.core.fitting.knot_vector import averaged_knot_vector
from nurbs_cnc.core.fitting.lower_spline import ObjectiveWeights, fit_lower_spline
from nurbs_cnc.core.fitting.parameter_correction import project_parameters
from nurbs_cnc.core.fitting.parameters import chord_length_parameters
from nurbs_cnc.core.fitting.result import FitReport, FitResult, FitStatus, IterationRecord, SeamReport
from nurbs_cnc.core.fitting.start_constraints import EndConditions
from nurbs_cnc.core.fitting.upper_spline import fit_upper_spline, orientation_errors
from nurbs_cnc.core.geometry import NurbsCurve
from nurbs_cnc.core.geometry.arclength import arc_length
from nurbs_cnc.core.geometry.knots import node_insertion_knot

__all__ = ["FitProblem", "run_tolerance_loop"]


@dataclass(frozen=True)
class FitProblem:
    """Validated input of the loop (built by :func:`nurbs_cnc.core.fitting.fit_toolpath`).

    q (M + 1, d) mm; orientation (M + 1, 3) unit vectors or None; tolerances None = not checked;
    ``insertions`` nodes per pass (None: 1 below AUTO_SINGLE_BELOW control points, else
    AUTO_GROWTH of the count).
    """

    q: np.ndarray
    orientation: np.ndarray | None
    closed: bool
    degree: int
    weights: ObjectiveWeights
    tol_position: float | None
    tol_chord: float | None
    tol_orientation: float | None
    initial_control_points: int
    max_control_points: int
    tool_axis_length: float
    start_order: int = 2
    end_order: int = 0              # open paths: 0 (end point) or 1 (and tangent); closed: start_order
    derivative_window: int = 7
    constraints: tuple = ()
    insertions: int | None = None
    chord_eps: float | None = None
    dropped_points: tuple[int, ...] = ()
    source: str = ""
    upper_closed: bool = False


@dataclass
class _Pass:
    lower: NurbsCurve
    upper: NurbsCurve | None
    u: np.ndarray
    e: np.ndarray
    Q: np.ndarray | None  # None when no chord tolerance is checked (computed for the final pass only)
    theta: np.ndarray | None
    violation: float  # the largest of the three normalized errors (<= 1: all tolerances hold)
    u_next: np.ndarray  # parameters for the next fit (see _trusted)


# A foot point is trusted as the next parameter only where the curve passes within this fraction of
# the local point spacing; farther away the projection lands on whatever part of a poor early fit is
# nearest, and the parameters bunch up for good.
TRUST = 0.5


def _trusted(q, u_old, u_foot, e):
    chords = np.linalg.norm(np.diff(q, axis=0), axis=1)
    spacing = np.minimum(np.concatenate(([np.inf], chords)), np.concatenate((chords, [np.inf])))
    u = np.where(e <= TRUST * spacing, u_foot, u_old)
    return np.maximum.accumulate(u)


def _ratio(value, tol):
    return 0.0 if tol is None else value / tol


def _violation(problem: FitProblem, e, Q, theta) -> float:
    r = [_ratio(float(e.max()), problem.tol_position)]
    if Q is not None:
        r.append(_ratio(float(Q.sum()), problem.tol_chord))
    if theta is not None:
        r.append(_ratio(float(theta.max()), problem.tol_orientation))
    return max(r)


def _candidates(problem: FitProblem, p: _Pass) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Locations u*, their normalized violations (> 1), and which measure, worst first."""
    where, how, what = [], [], []
    if problem.tol_position is not None:
        where.append(p.u)
        how.append(p.e / problem.tol_position)
        what.append(np.full(p.u.size, 0))
    if p.Q is not None and problem.tol_chord is not None and p.Q.sum() > problem.tol_chord:
        du = np.diff(p.u)
        with np.errstate(divide="ignore", invalid="ignore"):
            local = np.where(du > 0, p.Q / (problem.tol_chord * du / (p.u[-1] - p.u[0])), 0.0)
        where.append(0.5 * (p.u[:-1] + p.u[1:]))
        how.append(local)
        what.append(np.full(du.size, 1))
    if p.theta is not None and problem.tol_orientation is not None:
        where.append(p.u)
        how.append(p.theta / problem.tol_orientation)
        what.append(np.full(p.u.size, 2))
    if not where:
        return np.zeros(0), np.zeros(0), np.zeros(0, int)
    u = np.concatenate(where)
    v = np.concatenate(how)
    m = np.concatenate(what)
    keep = (v > 1.0) & (u > p.u[0]) & (u < p.u[-1])
    order = np.argsort(-v[keep], kind="stable")
    return u[keep][order], v[keep][order], m[keep][order]


_MEASURES = ("point error", "chord error", "orientation error")


def _insert_nodes(knots: np.ndarray, degree: int, locations: np.ndarray, count: int,
                  u_bar: np.ndarray) -> tuple[np.ndarray, list]:
    """Insert up to ``count`` nodes at ``locations`` (worst first), keeping them apart.

    Two nodes of one pass are more than ``degree - 1`` knot spans apart (of the knots at the start
    of the pass): a node lowers the error in the spans around it as well, so refining every
    violating span at once would overshoot the count. See :func:`_admissible_knot` for where the
    knot goes.
    """
    U = np.asarray(knots, dtype=float)
    breaks = np.unique(U)
    spans = np.searchsorted(breaks, locations, side="right")
    separation = max(degree - 1, 0)
    blocked = np.zeros(breaks.size + 1, dtype=bool)
    inserted = []
    for u_star, span in zip(locations, spans):
        if len(inserted) >= count:
            break
        if blocked[max(span - separation, 0): span + separation + 1].any():
            continue
        u_hat = _admissible_knot(U, degree, float(u_star), u_bar)
        if u_hat is None:
            continue
        U = np.insert(U, int(np.searchsorted(U, u_hat, side="right")), u_hat)  # Eq. 3.26
        blocked[span] = True
        inserted.append(float(u_star))
    return U, inserted


# Nodes per pass when not given: one (the thesis) below this many control points, else this
# fraction of the current count, so that a large fit needs tens of passes, not thousands.
AUTO_SINGLE_BELOW = 100
AUTO_GROWTH = 0.1
# A knot span holding more than this many times p + 1 data points is split where its error is,
# whatever the node rule says (see _admissible_knot).
LONG_SPAN = 2


def _auto_insertions(n_control: int) -> int:
    return 1 if n_control < AUTO_SINGLE_BELOW else max(1, int(AUTO_GROWTH * n_control))


def _admissible_knot(U: np.ndarray, degree: int, u_star: float, u_bar: np.ndarray) -> float | None:
    """A knot to insert for more freedom at u*, keeping data in both spans it creates.

    Interior knots stay simple (multiplicity 1), so the fit keeps C^(p-1) continuity: a repeated
    knot would put a kink (p-fold) or a jerk step into the toolpath.

    First choice: the knot that places a node at u* (Eq. 3.24-3.25). Where that would empty a
    span (dense knots, sparse data), the knot goes to u* itself, then to the midpoints between
    the data parameters next to u*, nearest first.
    """
    candidates = []
    try:
        candidates.append(node_insertion_knot(U, degree, u_star))  # Eq. 3.24-3.25
    except InputError:
        pass
    # The node knot can fall outside the span holding u*; if that span is long (many points), it
    # would never be split and its error never fixed (e.g. the first span, whose shape the fixed
    # C^2 start conditions set): split it at its middle data point first.
    at = int(np.searchsorted(U, u_star, side="right"))
    in_span = u_bar[(u_bar > U[at - 1]) & (u_bar < U[min(at, U.size - 1)])]
    if in_span.size >= LONG_SPAN * (degree + 1) and not (candidates and U[at - 1] < candidates[0] < U[at]):
        candidates.insert(0, float(in_span[in_span.size // 2]))
    k = int(np.searchsorted(u_bar, u_star))
    near = u_bar[max(k - 3, 0): k + 4]
    mids = 0.5 * (near[:-1] + near[1:])
    candidates += [u_star] + sorted(mids.tolist(), key=lambda m: abs(m - u_star))
    scale = U[-1] - U[0]
    inner = u_bar[1:-1]  # the end points are fixed by the end conditions: they determine nothing
    for u_hat in candidates:
        if not U[0] < u_hat < U[-1]:
            continue
        at = int(np.searchsorted(U, u_hat, side="right"))
        left, right = U[at - 1], U[at]
        if u_hat - left <= 1e-9 * scale or right - u_hat <= 1e-9 * scale:
            continue
        if not (np.any((inner >= left) & (inner < u_hat)) and np.any((inner >= u_hat) & (inner < right))):
            continue
        return float(u_hat)
    return None


def _chord_errors(problem: FitProblem, lower: NurbsCurve, u: np.ndarray) -> np.ndarray:
    if problem.chord_eps is not None:
        eps = problem.chord_eps
    else:
        # Eq. 3.59 tolerance per chord: three digits of the tolerance spread over the chords.
        scale = problem.tol_chord if problem.tol_chord is not None else 0.005
        eps = max(1e-3 * scale / u.size, 1e-15)
    return chord_errors(lower, problem.q, u, eps)


def _pin_constrained(problem: FitProblem, lower: NurbsCurve, u_old: np.ndarray, u: np.ndarray):
    """Constrained points keep the parameter their constraint was imposed at (the others stay ordered)."""
    u = u.copy()
    for k in sorted({c.index for c in problem.constraints}):
        u[k] = u_old[k]
        u[:k] = np.minimum(u[:k], u_old[k])
        u[k + 1:] = np.maximum(u[k + 1:], u_old[k])
    return u, np.linalg.norm(lower(u) - problem.q, axis=1)


def _evaluate(problem: FitProblem, knots, u, ends) -> _Pass:
    p = problem.degree
    P = fit_lower_spline(problem.q, u, knots, p, problem.weights, ends, problem.constraints)
    lower = NurbsCurve(P, knots, p)
    u_old = u
    u, e = project_parameters(lower, problem.q, u)
    if problem.constraints:
        u, e = _pin_constrained(problem, lower, u_old, u)
    # Without a chord tolerance the chord errors only go into the report: computed once, at the end.
    Q = _chord_errors(problem, lower, u) if problem.tol_chord is not None else None
    current = _Pass(lower, None, u, e, Q, None, _violation(problem, e, Q, None), _trusted(problem.q, u_old, u, e))
    # Fig. 3.9: the upper spline is fitted once the lower one holds its tolerances.
    if problem.orientation is not None and current.violation <= 1.0:
        _add_upper(problem, current)
    return current


def _add_upper(problem: FitProblem, p: _Pass) -> None:
    p.upper = fit_upper_spline(p.lower, p.u, problem.orientation, problem.tool_axis_length, problem.weights,
                               closed=problem.upper_closed, start_order=problem.start_order,
                               window=problem.derivative_window)
    p.theta = orientation_errors(p.lower, p.upper, p.u, problem.orientation)
    p.violation = _violation(problem, p.e, p.Q, p.theta)


def _record(iteration: int, p: _Pass, inserted=(), reason="") -> IterationRecord:
    M = p.u.size - 1
    return IterationRecord(
        iteration=iteration, control_points=p.lower.n_control_points, max_error=float(p.e.max()),
        mean_error=float(p.e.sum() / max(M - 1, 1)),  # Eq. 3.67
        chord_error_sum=None if p.Q is None else float(p.Q.sum()),
        max_orientation_error=None if p.theta is None else float(p.theta.max()),
        inserted=tuple(inserted), reason=reason)


def _seam(problem: FitProblem, p: _Pass) -> SeamReport | None:
    if not problem.closed:
        return None
    u0, um = p.lower.domain
    D = p.lower.derivatives(np.array([u0, um]), 2)
    jumps = tuple(float(np.linalg.norm(D[r, 1] - D[r, 0])) for r in range(3))
    axis = None
    if p.upper is not None:
        T = p.upper.derivatives(np.array([u0, um]), 2) - D
        axis = tuple(float(np.linalg.norm(T[r, 1] - T[r, 0])) for r in range(3))
    return SeamReport(order=problem.start_order, jumps=jumps, tool_axis_jumps=axis)


def run_tolerance_loop(problem: FitProblem, progress: Callable[[IterationRecord], bool | None] | None = None
                       ) -> FitResult:
    """Fit, correct, check and refine until the tolerances hold (Fig. 3.9); see the module doc.

    ``progress`` is called with each pass's :class:`IterationRecord`; returning False cancels the fit
    (status CANCELLED, the best pass so far is returned).
    """
    start = time.perf_counter()
    q, p = problem.q, problem.degree
    u = chord_length_parameters(q)  # Eq. 3.31-3.32
    ends = EndConditions.from_data(u, q, closed=problem.closed, order=problem.start_order,
                                   end_order=problem.end_order, window=problem.derivative_window)
    knots = averaged_knot_vector(u, problem.initial_control_points, p)  # Eq. 3.33-3.35
    history: list[IterationRecord] = []
    best: _Pass | None = None
    iteration = 0
    while True:
        current = _evaluate(problem, knots, u, ends)
        if best is None or current.violation <= best.violation:
            best = current
        n_control = current.lower.n_control_points
        if current.violation <= 1.0:
            history.append(_record(iteration, current))
            status, message = FitStatus.CONVERGED, (
                f"tolerances met with {n_control} control points after {iteration} node insertion(s)")
            break
        locations, _, measures = _candidates(problem, current)
        room = problem.max_control_points - n_control
        auto = _auto_insertions(n_control) if problem.insertions is None else problem.insertions
        count = min(auto, room)
        new_knots, inserted = _insert_nodes(knots, p, locations, count, current.u_next) if count > 0 else (knots, [])
        reason = _MEASURES[int(measures[0])] if measures.size else ""
        if not inserted:
            history.append(_record(iteration, current, reason=reason))
            if room <= 0:
                status = FitStatus.MAX_CONTROL_POINTS
                message = (f"tolerances not met at the cap of {problem.max_control_points} control points; "
                           f"best fit: {_summary(problem, best)}{_weight_hint(problem, best)}")
            else:
                status = FitStatus.STALLED
                message = (f"no node can be inserted near the violating points with {n_control} control points "
                           f"(the knot spans there hold a single data point each): the remaining error comes from "
                           f"the chord and jerk weights (beta = {problem.weights.beta:g}, alpha = "
                           f"{problem.weights.alpha:g}) or from the end conditions; "
                           f"best fit: {_summary(problem, best)}")
            break
        record = _record(iteration, current, inserted, reason)
        history.append(record)
        if progress is not None and progress(record) is False:
            status = FitStatus.CANCELLED
            message = f"cancelled after {iteration + 1} pass(es); best fit: {_summary(problem, best)}"
            break
        knots, u = new_knots, current.u_next
        iteration += 1

    final = current if status is FitStatus.CONVERGED else best
    if final.Q is None:
        final.Q = _chord_errors(problem, final.lower, final.u)
    if problem.orientation is not None and final.upper is None:
        _add_upper(problem, final)
    if status is FitStatus.CONVERGED and progress is not None:
        progress(history[-1])
    return _result(problem, final, status, message, history, start)


def _weight_hint(problem: FitProblem, p: _Pass) -> str:
    """Why a fit with about as many control points as points still misses: the weights."""
    w = problem.weights
    if p.lower.n_control_points < 0.75 * problem.q.shape[0] or not (w.alpha > 0 or w.beta > 0):
        return ""
    return (f" (with {p.lower.n_control_points} control points for {problem.q.shape[0]} points the error likely comes "
            f"from the weights, beta = {w.beta:g} and alpha = {w.alpha:g}: the jerk objective of a turn grows "
            f"with the path length^5 over its radius^3, so a long path or tight turns want a far smaller alpha)")


def _summary(problem: FitProblem, p: _Pass) -> str:
    parts = [f"{p.lower.n_control_points} control points", f"max point error {p.e.max():.6g} mm"]
    if p.Q is not None:
        parts.append(f"chord-error sum {p.Q.sum():.6g}")
    if p.theta is not None:
        parts.append(f"max orientation error {p.theta.max():.6g} rad")
    return ", ".join(parts)


def _result(problem: FitProblem, p: _Pass, status: FitStatus, message: str, history, start) -> FitResult:
    M = p.u.size - 1
    length = arc_length(p.lower, eps=1e-8).length  # the thesis' 'true length' eps; documents redo it finer
    report = FitReport(
        status=status.value, message=message, degree=problem.degree, points=M + 1,
        control_points=p.lower.n_control_points, initial_control_points=problem.initial_control_points,
        iterations=len(history) - 1, max_error=float(p.e.max()), mean_error=float(p.e.sum() / max(M - 1, 1)),
        chord_error_sum=float(p.Q.sum()),
        max_orientation_error=None if p.theta is None else float(p.theta.max()), length=float(length),
        closed=problem.closed,
        tolerances={"position_mm": problem.tol_position, "chord_error_sum": problem.tol_chord,
                    "orientation_rad": problem.tol_orientation},
        weights={"gamma": problem.weights.gamma, "beta": problem.weights.beta, "alpha": problem.weights.alpha},
        tool_axis_length=problem.tool_axis_length if problem.orientation is not None else None,
        elapsed_s=time.perf_counter() - start, history=tuple(history), seam=_seam(problem, p),
        dropped_points=problem.dropped_points, source=problem.source)
    return FitResult(status=status, tool_tip=p.lower, tool_axis_top=p.upper, parameters=p.u, point_errors=p.e,
                     chord_errors=p.Q, orientation_errors=p.theta, report=report)

