"""The tolerance loop of the double-spline fit (thesis Fig. 3.9, Sec. 3.4.1), with the safety check.

The thesis' loop (``FitOptions.thesis()``)::

    chord-length parameters (Eq. 3.31-3.32), n + 1 = floor((M + 1)/20) + 1 control points,
    averaged knots (Eq. 3.33-3.35)
    repeat:
        fit the lower spline (one KKT solve, Eq. 3.46 / 3.66)
        correct the parameters by point projection (Eq. 3.48-3.53) -> point errors e_k
        chord errors Q_ek (Eq. 3.55-3.59), when a chord tolerance is set
        once the lower spline holds e_max (and Q_max): fit the upper spline on the same knots and
        parameters (Eq. 3.47) -> e_theta_k (Eq. 3.54)
        once those hold too: the curve against the CL polyline between the points, both ways
        (:mod:`.deviation`; not in the thesis: it checks the data points only)
        stop when all hold, else insert a node at the worst point (Eq. 3.24-3.28), up to the cap

The default runs the same steps in another order, because correcting the parameters on every
pass makes the loop insert knots for the parameters' errors, not the curve's (a poor early fit
moves them by its own error, and the next fits follow): 1.2 to 5 times the control points on the
built-in examples, and fits that never converge on dense data.

    1. the loop above at the chord-length parameters (no correction): the point errors are then
       the distances C(u_k) - q_k, which bound the foot-point distances from above, and every
       added knot lowers the least-squares error (nested spline spaces); an initial knot vector
       from the data's turning (:func:`~.knot_vector.adaptive_knot_vector`); a quarter more knots
       per pass, one per violating knot span;
    2. the knots redistributed where the converged fit needs them and their count bisected down
       (:func:`~.knot_removal.knot_density`), each count fitted and checked in full;
    3. parameter correction by projection (Eq. 3.48-3.53), kept while it lowers the error, and
       step 2 again at the corrected parameters;
    4. single knots removed where the removal bound says they are not needed (:mod:`.knot_removal`).

Every candidate is fitted and checked in full (points, tool axis, and the deviation from the
polyline between the points); a fit is returned as converged only when all hold.

Which point is "worst" when several tolerances fail: every location gets a normalized violation,
e_k / e_max, e_theta_k / e_theta_max at u_bar_k, Q_ek / (Q_max du_k) at the middle of chord k (the
chord tolerance spread over the parameter range), and the deviation ratio at the worst place of
each polyline span; the largest decides.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting.chord_error import chord_errors
from nurbs_cnc.core.fitting.deviation import Deviation, polyline_deviation
from nurbs_cnc.core.fitting.diagnosis import diagnose
from nurbs_cnc.core.fitting.knot_removal import knot_density, redistributed_knots, removal_bounds
from nurbs_cnc.core.fitting.knot_vector import adaptive_knot_vector, averaged_knot_vector, every_span_holds_data
from nurbs_cnc.core.fitting.lower_spline import ObjectiveScale, ObjectiveWeights, fit_lower_spline
from nurbs_cnc.core.fitting.parameter_correction import project_parameters
from nurbs_cnc.core.fitting.parameters import chord_length_parameters
from nurbs_cnc.core.fitting.polyline import Polyline, cl_polyline
from nurbs_cnc.core.fitting.result import FitReport, FitResult, FitStatus, IterationRecord, SeamReport
from nurbs_cnc.core.fitting.start_constraints import EndConditions
from nurbs_cnc.core.fitting.upper_spline import fit_upper_spline, orientation_errors
from nurbs_cnc.core.geometry import NurbsCurve
from nurbs_cnc.core.geometry.arclength import arc_length
from nurbs_cnc.core.geometry.knots import node_insertion_knot

__all__ = ["FitProblem", "run_tolerance_loop"]


@dataclass(frozen=True)
class FitProblem:
    """Validated input of the loop (built by :func:`nurbs_cnc.core.fitting.prepare_problem`).

    ``polyline`` holds the points the fit runs on (the data and the interior samples of long
    spans; q and orientation are its rows), their allowances and where each came from.
    Tolerances None = not checked; ``insertions`` nodes per pass (None: up to a quarter of
    the count, one per violating knot span); ``initial_control_points`` None: from the data (adaptive knots).
    """

    polyline: Polyline
    closed: bool
    degree: int
    weights: ObjectiveWeights
    tol_position: float | None
    tol_chord: float | None
    tol_orientation: float | None
    initial_control_points: int | None
    max_control_points: int
    tool_axis_length: float
    start_order: int = 2
    end_order: int = 0              # open paths: 0 (end point) or 1 (and tangent); closed: start_order
    periodic: int = 0               # closed paths with start_order 0: the seam's equality order
    derivative_window: int = 7
    constraints: tuple = ()
    insertions: int | None = None
    chord_eps: float | None = None
    dropped_points: tuple[int, ...] = ()
    source: str = ""
    upper_closed: bool = False
    scale_free: bool = True
    remove_knots: bool = True
    minimum_control_points: int = 4
    n_data: int = 0                 # data points (rows of the polyline that are not samples)

    @property
    def q(self) -> np.ndarray:
        return self.polyline.points

    @property
    def orientation(self) -> np.ndarray | None:
        return self.polyline.axes


@dataclass
class _Pass:
    lower: NurbsCurve
    upper: NurbsCurve | None
    u: np.ndarray
    e: np.ndarray
    Q: np.ndarray | None  # None when no chord tolerance is checked (computed for the final pass only)
    theta: np.ndarray | None
    violation: float  # the largest of the normalized errors (<= 1: all tolerances hold)
    u_next: np.ndarray  # parameters for the next fit (see _trusted)
    deviation: Deviation | None = None
    point_violation: float = 0.0  # points, chord and orientation only (the deviation is checked after)


# A foot point is trusted as the next parameter only where the curve passes within this fraction of
# the local point spacing; farther away the projection lands on whatever part of a poor early fit is
# nearest, and the parameters bunch up for good. (The default corrects converged fits only, and
# keeps a correction only when the fit on it is better: see _correct.)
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


_MEASURES = ("point error", "chord error", "orientation error", "deviation between points",
             "tool-axis deviation between points")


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
    if p.deviation is not None:
        where.append(p.deviation.span_worst_u)
        how.append(p.deviation.span_violation)
        what.append(3 + p.deviation.span_worst_kind)
    if not where:
        return np.zeros(0), np.zeros(0), np.zeros(0, int)
    u = np.concatenate(where)
    v = np.concatenate(how)
    m = np.concatenate(what)
    keep = (v > 1.0) & (u > p.u[0]) & (u < p.u[-1])
    order = np.argsort(-v[keep], kind="stable")
    return u[keep][order], v[keep][order], m[keep][order]


def _insert_nodes(knots: np.ndarray, degree: int, locations: np.ndarray, count: int,
                  u_bar: np.ndarray, need_data: bool, violations: np.ndarray | None = None) -> tuple[np.ndarray, list]:
    """Insert up to ``count`` nodes at ``locations`` (worst first).

    One node per pass (the thesis), or several kept more than ``degree - 1`` knot spans apart
    when ``violations`` is None: a node lowers the error in the spans around it as well. With
    ``violations`` (the default's batches) one location per knot span, and a span whose error is
    v tolerances is cut into ceil(v^(1/(p+1))) parts, at most MAX_SPLIT (the error of a degree-p
    spline falls with the span length^(p+1)). See :func:`_admissible_knot` for where a knot goes.
    """
    U = np.asarray(knots, dtype=float)
    breaks = np.unique(U)
    spans = np.searchsorted(breaks, locations, side="right")
    separation = 0 if violations is not None else max(degree - 1, 0)
    blocked = np.zeros(breaks.size + 1, dtype=bool)
    inserted = []
    for j, (u_star, span) in enumerate(zip(locations, spans)):
        if len(inserted) >= count:
            break
        if blocked[max(span - separation, 0): span + separation + 1].any():
            continue
        targets = [float(u_star)]
        if violations is not None and 1 <= span < breaks.size:
            a, b = breaks[span - 1], breaks[span]
            held = int(np.count_nonzero((u_bar > a) & (u_bar < b)))  # each part keeps a few data points
            parts = int(min(np.ceil(violations[j] ** (1.0 / (degree + 1))), MAX_SPLIT, held // (degree + 1)))
            if parts > 2:
                targets = list(a + (b - a) * np.arange(1, parts) / parts)
        before = len(inserted)
        for target in targets[: count - len(inserted)]:
            u_hat = _admissible_knot(U, degree, target, u_bar, need_data)
            if u_hat is None:
                continue
            U = np.insert(U, int(np.searchsorted(U, u_hat, side="right")), u_hat)  # Eq. 3.26
            inserted.append(target)
        if len(inserted) > before:
            blocked[span] = True
    return U, inserted


# Nodes per pass by default: this fraction of the count, at the worst places, one per knot span or,
# where the error is many tolerances, up to MAX_SPLIT - 1 (a node fixes its neighbours' errors too:
# more at once overshoot, which the redistribution then has to undo).
GROWTH = 0.25
MAX_SPLIT = 4
# A knot span holding more than this many times p + 1 data points is split where its error is,
# whatever the node rule says (see _admissible_knot).
LONG_SPAN = 2
# Without the jerk term every knot span must hold data (Phi^T Phi of Eq. 3.46 stays regular);
# with it a span may be empty, but not shorter than this fraction of the data chord it cuts.
MIN_SPAN = 0.25


def _admissible_knot(U: np.ndarray, degree: int, u_star: float, u_bar: np.ndarray, need_data: bool) -> float | None:
    """A knot to insert for more freedom at u*, keeping data in both spans it creates.

    Interior knots stay simple (multiplicity 1), so the fit keeps C^(p-1) continuity: a repeated
    knot would put a kink (p-fold) or a jerk step into the toolpath.

    First choice: the knot that places a node at u* (Eq. 3.24-3.25). Where that would empty a
    span (dense knots, sparse data), the knot goes to u* itself, then to the midpoints between
    the data parameters next to u*, nearest first. With ``need_data`` False (the jerk term
    regularizes the fit) a span without data is allowed.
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
        if need_data:
            gap = 1e-9 * scale
        else:
            chord = int(np.clip(np.searchsorted(u_bar, u_hat) - 1, 0, u_bar.size - 2))
            gap = MIN_SPAN * (u_bar[chord + 1] - u_bar[chord])
        if u_hat - left <= gap or right - u_hat <= gap:
            continue
        if need_data and not (np.any((inner >= left) & (inner < u_hat)) and np.any((inner >= u_hat) & (inner < right))):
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


@dataclass
class _Context:
    """What every pass of one fit shares."""

    problem: FitProblem
    ends: EndConditions
    scale: ObjectiveScale | None
    history: list = field(default_factory=list)


def _evaluate(ctx: _Context, knots, u, correct: bool = True) -> _Pass:
    """One pass: fit at ``u``; with ``correct`` project the points (Eq. 3.48-3.53), else measure the
    errors at ``u`` itself (the distances C(u_k) - q_k, an upper bound on the foot-point distance)."""
    problem = ctx.problem
    p = problem.degree
    P = fit_lower_spline(problem.q, u, knots, p, problem.weights, ctx.ends, problem.constraints, ctx.scale)
    lower = NurbsCurve(P, knots, p)
    u_old = u
    if correct:
        u, e = project_parameters(lower, problem.q, u)
        if problem.constraints:
            u, e = _pin_constrained(problem, lower, u_old, u)
        u_next = np.maximum.accumulate(u) if problem.scale_free else _trusted(problem.q, u_old, u, e)
    else:
        e = np.linalg.norm(lower(u) - problem.q, axis=1)
        u_next = u
    # Without a chord tolerance the chord errors only go into the report: computed once, at the end.
    Q = _chord_errors(problem, lower, u) if problem.tol_chord is not None else None
    violation = _violation(problem, e, Q, None)
    current = _Pass(lower, None, u, e, Q, None, violation, u_next, point_violation=violation)
    # Fig. 3.9: the upper spline is fitted once the lower one holds its tolerances.
    if problem.orientation is not None and current.violation <= 1.0:
        _add_upper(ctx, current)
    if current.violation <= 1.0 and problem.tol_position is not None:
        _add_deviation(problem, current)
    return current


def _add_upper(ctx: _Context, p: _Pass) -> None:
    problem = ctx.problem
    p.upper = fit_upper_spline(p.lower, p.u, problem.orientation, problem.tool_axis_length, problem.weights,
                               closed=problem.upper_closed, start_order=problem.start_order,
                               window=problem.derivative_window,
                               periodic=problem.periodic if problem.upper_closed else 0, scale=ctx.scale)
    p.theta = orientation_errors(p.lower, p.upper, p.u, problem.orientation)
    p.violation = p.point_violation = _violation(problem, p.e, p.Q, p.theta)


def _add_deviation(problem: FitProblem, p: _Pass) -> None:
    p.deviation = polyline_deviation(p.lower, p.upper, p.u, problem.polyline, problem.tol_position,
                                     problem.tol_orientation if p.upper is not None else None)
    p.violation = max(p.violation, p.deviation.violation, 2.0 if p.deviation.out_of_bounds > 0 else 0.0)


def _record(iteration: int, p: _Pass, inserted=(), reason="", removed=()) -> IterationRecord:
    M = p.u.size - 1
    return IterationRecord(
        iteration=iteration, control_points=p.lower.n_control_points, max_error=float(p.e.max()),
        mean_error=float(p.e.sum() / max(M - 1, 1)),  # Eq. 3.67
        chord_error_sum=None if p.Q is None else float(p.Q.sum()),
        max_orientation_error=None if p.theta is None else float(p.theta.max()),
        inserted=tuple(inserted), reason=reason, removed=tuple(removed),
        max_deviation=None if p.deviation is None else max(p.deviation.curve_to_polyline,
                                                            p.deviation.polyline_to_curve))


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
    return SeamReport(order=max(problem.start_order, problem.periodic), jumps=jumps, tool_axis_jumps=axis)


def _initial_knots(problem: FitProblem, u: np.ndarray) -> np.ndarray:
    if problem.initial_control_points is not None:
        return averaged_knot_vector(u, problem.initial_control_points, problem.degree)  # Eq. 3.33-3.35
    tol = problem.tol_position if problem.tol_position is not None else 0.0
    return adaptive_knot_vector(u, problem.q, problem.degree, tol, problem.minimum_control_points)


def _context(problem: FitProblem) -> tuple[_Context, np.ndarray]:
    u = chord_length_parameters(problem.q)  # Eq. 3.31-3.32
    ends = EndConditions.from_data(u, problem.q, closed=problem.closed, order=problem.start_order,
                                   end_order=problem.end_order, window=problem.derivative_window,
                                   periodic=problem.periodic)
    return _Context(problem, ends, ObjectiveScale.from_parameters(u) if problem.scale_free else None), u


def _solve(ctx: _Context, knots, u, progress):
    """The thesis' loop, or the default's steps 1-4 (module doc)."""
    if not ctx.problem.scale_free:
        return _refine(ctx, knots, u, progress, correct=True)
    status, message, best, current, iteration = _refine(ctx, knots, u, progress, correct=False)
    if status in (FitStatus.STALLED, FitStatus.MAX_CONTROL_POINTS):
        # Sparse data turning sharply: the chord-length parameters are too far from the curve's
        # own for a spline to follow. Start again correcting them on every pass (the thesis' loop),
        # without the smoothing the first attempt raised.
        fixed_u_scale, ctx.scale = ctx.scale, replace(ctx.scale, smoothing=None)
        retry = _refine(ctx, knots, u, progress, iteration + 1, correct=True)
        if not (retry[0] is FitStatus.CONVERGED or retry[2].violation < best.violation):
            ctx.scale = fixed_u_scale
        if retry[0] is FitStatus.CONVERGED or retry[2].violation < best.violation:
            status, message, best, current, iteration = retry
    if status is FitStatus.CONVERGED and ctx.problem.remove_knots and ctx.problem.tol_position is not None:
        current, iteration = _redistribute(ctx, current, iteration, progress)
        corrected = _correct(ctx, current)
        if corrected is not None:
            current, iteration = _redistribute(ctx, corrected, iteration, progress)
        current, iteration = _remove(ctx, current, iteration, progress)
    return status, message, best, current, iteration


# Dense data: the loop first runs on every k-th row (about FIT_ROWS of them, with every corner, every
# straight-span sample, and every row of a stretch where skipping rows would move the polyline by more
# than KEEP_SHAPE x tol_position), where a pass costs a fraction; the result is then checked, and where
# needed refined, on all rows. The rows skipped add nothing a spline with far fewer control points
# could use, but they are all checked.
FIT_ROWS = 2500
KEEP_SHAPE = 0.25


def _decimated(problem: FitProblem) -> tuple[FitProblem, np.ndarray] | None:
    poly = problem.polyline
    n = poly.points.shape[0]
    if not problem.scale_free or n <= FIT_ROWS or problem.constraints:
        return None
    step = int(np.ceil(n / FIT_ROWS))
    keep = np.zeros(n, dtype=bool)
    keep |= _shape_rows(poly.points, step, KEEP_SHAPE * problem.tol_position)
    keep[poly.corners] = True
    sample = poly.origin < 0
    keep |= sample | np.concatenate((sample[1:], [False])) | np.concatenate(([False], sample[:-1]))
    rows = np.flatnonzero(keep)
    sub = cl_polyline(poly.points[rows], None if poly.axes is None else poly.axes[rows], closed=poly.closed,
                      tol=problem.tol_position or 0.0, resample_long_spans=False)
    sub = replace(sub, origin=poly.origin[rows])
    return replace(problem, polyline=sub, max_control_points=min(problem.max_control_points, rows.size)), rows


def _shape_rows(q: np.ndarray, step: int, eps: float) -> np.ndarray:
    """Rows to keep so that the polyline through them stays within eps of the one through all:
    blocks of ``step`` rows whose points leave their chord by more are halved, recursively."""
    n = q.shape[0]
    keep = np.zeros(n, dtype=bool)
    keep[[0, -1]] = True
    open_block = np.ones(int(np.ceil((n - 1) / step)), dtype=bool)
    while step >= 1 and open_block.any():
        starts = np.arange(open_block.size) * step
        ends = np.minimum(starts + step, n - 1)
        rows = np.arange(n - 1)
        block = np.minimum(rows // step, open_block.size - 1)
        a, b = q[starts[block]], q[ends[block]]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", q[rows] - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        d = q[rows] - a - t[:, None] * ab
        bad = np.zeros(open_block.size, dtype=bool)
        np.logical_or.at(bad, block, np.einsum("ij,ij->i", d, d) > eps * eps)
        good = open_block & ~bad
        keep[starts[good]] = True
        keep[ends[good]] = True
        if step == 1:
            keep[starts[open_block]] = True
            keep[ends[open_block]] = True
            break
        # The bad blocks split into two of half the size for the next round.
        child = np.zeros(int(np.ceil((n - 1) / (step // 2 or 1))), dtype=bool)
        half = max(step // 2, 1)
        for offset in range(int(np.ceil(step / half))):
            idx = (np.flatnonzero(open_block & bad) * step + offset * half) // half
            child[idx[idx < child.size]] = True
        open_block, step = child, half
    return keep


def _spread(u_all: np.ndarray, rows: np.ndarray, u_rows: np.ndarray) -> np.ndarray:
    """Parameters of every row from those of ``rows`` (linear in the chord-length parameter)."""
    return np.maximum.accumulate(np.interp(u_all, u_all[rows], u_rows))


def run_tolerance_loop(problem: FitProblem, progress: Callable[[IterationRecord], bool | None] | None = None
                       ) -> FitResult:
    """Fit, correct, check and refine until the tolerances hold (Fig. 3.9); see the module doc.

    ``progress`` is called with each pass's :class:`IterationRecord`; returning False cancels the fit
    (status CANCELLED, the best pass so far is returned).
    """
    start = time.perf_counter()
    ctx, u = _context(problem)
    decimated = _decimated(problem)
    result = None
    if decimated is not None:
        sub_problem, rows = decimated
        sub_ctx, sub_u = _context(sub_problem)
        knots = _initial_knots(sub_problem, sub_u)
        initial = knots.size - problem.degree - 1
        status, message, best, current, iteration = _solve(sub_ctx, knots, sub_u, progress)
        ctx.history.extend(sub_ctx.history)
        if status is FitStatus.CONVERGED:
            result = _refine(ctx, current.lower.knots, _spread(u, rows, current.u), progress, iteration + 1,
                             correct=False)
    if result is None:
        ctx.history.clear()
        knots = _initial_knots(problem, u)
        initial = knots.size - problem.degree - 1
        result = _solve(ctx, knots, u, progress)
    status, message, best, current, iteration = result
    final = current if status is FitStatus.CONVERGED else best
    where = None
    if final.Q is None:
        final.Q = _chord_errors(problem, final.lower, final.u)
    if problem.orientation is not None and final.upper is None:
        _add_upper(ctx, final)
    if final.deviation is None and problem.tol_position is not None:
        _add_deviation(problem, final)
    if status is FitStatus.CONVERGED:
        message = (f"tolerances met with {final.lower.n_control_points} control points after "
                   f"{iteration} pass(es)")
        if progress is not None:
            progress(ctx.history[-1])
    else:
        text, where = diagnose(problem, final, {FitStatus.MAX_CONTROL_POINTS: "cap"}.get(status, status.value))
        message = f"{message}; {text}; best fit: {_summary(problem, final)}" if text else \
            f"{message}; best fit: {_summary(problem, final)}"
        # A best fit that leaves the data's box by more than its own point errors explain is an
        # excursion (a loop, a control point far off the part), not an approximation to look at.
        if (status is not FitStatus.CANCELLED and final.deviation is not None
                and final.deviation.out_of_bounds > float(final.e.max())):
            status = FitStatus.OUT_OF_BOUNDS
            message = (f"the best fit leaves the data's bounding box by {final.deviation.out_of_bounds:.6g} mm "
                       f"(more than the tolerance): it is not a toolpath to run; {message}")
    return _result(problem, final, status, message, ctx.history, start, initial, where)


# A deviation between two points whose chord already holds a knot is a bulge the points leave free:
# a knot there only adds freedom, so the jerk term there is raised instead (by SMOOTHING, at most
# to MAX_SMOOTHING: past it the data, not the weights, decide).
SMOOTHING = 10.0
MAX_SMOOTHING = 1e8


def _smooth_bulges(ctx: _Context, knots, current: _Pass, locations, violations, measures):
    """Raise the jerk weight on the chords where the curve bulges between points with a knot
    inside; returns the remaining candidates and whether any chord was smoothed."""
    u = current.u
    chord = np.clip(np.searchsorted(u, locations, side="right") - 1, 0, u.size - 2)
    inner = np.unique(knots)[1:-1]
    has_knot = np.searchsorted(inner, u[chord + 1]) > np.searchsorted(inner, u[chord], side="right")
    bulge = (measures == 3) & has_knot  # the tool axis' deviations need knots, not smoothing
    if not bulge.any():
        return locations, violations, measures, False
    scale = ctx.scale
    smoothing = np.ones(u.size - 1) if scale.smoothing is None else scale.smoothing.copy()
    hit = np.unique(np.clip(chord[bulge][:, None] + np.arange(-1, 2), 0, u.size - 2))
    raised = smoothing[hit] < MAX_SMOOTHING
    smoothing[hit] = np.minimum(smoothing[hit] * SMOOTHING, MAX_SMOOTHING)
    ctx.scale = replace(scale, smoothing=smoothing)
    return locations[~bulge], violations[~bulge], measures[~bulge], bool(raised.any())


def _refine(ctx: _Context, knots, u, progress, iteration: int = 0, correct: bool = True):
    """Fig. 3.9: insert nodes until every check holds, the cap is reached or no node fits; with
    ``correct`` False at the fixed parameters ``u`` (the default's step 1)."""
    problem = ctx.problem
    p = problem.degree
    best: _Pass | None = None
    need_data = problem.weights.alpha == 0 or not problem.scale_free  # the thesis: data in every span
    while True:
        current = _evaluate(ctx, knots, u, correct)
        if best is None or current.violation <= best.violation:
            best = current
        n_control = current.lower.n_control_points
        if current.violation <= 1.0:
            ctx.history.append(_record(iteration, current))
            return FitStatus.CONVERGED, "", best, current, iteration
        locations, violations, measures = _candidates(problem, current)
        smoothed = False
        if problem.scale_free:
            locations, violations, measures, smoothed = _smooth_bulges(ctx, knots, current, locations, violations,
                                                                       measures)
        room = problem.max_control_points - n_control
        batch = problem.insertions is None
        count = min(max(1, int(np.ceil(GROWTH * n_control))) if batch else problem.insertions, room)
        new_knots, inserted = (_insert_nodes(knots, p, locations, count, current.u_next, need_data,
                                             violations if batch else None) if room > 0 else (knots, []))
        reason = _MEASURES[int(measures[0])] if measures.size else "deviation between points (smoothed)"
        if not inserted and smoothed:
            _note(ctx, progress, _record(iteration, current, reason=reason))
            u = current.u_next
            iteration += 1
            continue
        if not inserted:
            ctx.history.append(_record(iteration, current, reason=reason))
            if room <= 0:
                status = FitStatus.MAX_CONTROL_POINTS
                message = f"tolerances not met at the cap of {problem.max_control_points} control points"
            else:
                status = FitStatus.STALLED
                message = (f"tolerances not met: no node can be inserted where they fail with {n_control} control "
                           f"points (the knot spans there hold a single data point each)")
            return status, message, best, current, iteration
        record = _record(iteration, current, inserted, reason)
        ctx.history.append(record)
        if progress is not None and progress(record) is False:
            return FitStatus.CANCELLED, f"cancelled after {iteration + 1} pass(es)", best, current, iteration
        knots, u = new_knots, current.u_next
        iteration += 1


# The count search stops at this fraction of the count (a few knots either way do not pay for
# more trials on a large fit). Parameter correction: up to CORRECTIONS projections, kept while each
# lowers the violation by IMPROVEMENT.
SEARCH_RESOLUTION = 0.02
CORRECTIONS = 4
IMPROVEMENT = 0.02


def _redistribute(ctx: _Context, current: _Pass, iteration: int, progress):
    """The fewest control points the tolerances allow with knots where the fit needs them: de
    Boor's equidistribution (:func:`~.knot_removal.knot_density`) of a converged fit, and a
    bisection on the count, each count fitted at the fit's parameters and checked in full."""
    problem = ctx.problem
    p = problem.degree
    curves, tolerances = [current.lower], [problem.tol_position]
    if current.upper is not None and problem.tol_orientation is not None:
        curves.append(current.upper)
        tolerances.append(problem.tool_axis_length * problem.tol_orientation)
    density = knot_density(curves, tolerances)
    u0, um = current.lower.domain
    low, high = problem.minimum_control_points - 1, current.lower.n_control_points
    while high - low > max(1, int(SEARCH_RESOLUTION * high)):
        n = (low + high) // 2
        inner = every_span_holds_data(redistributed_knots(*density, n, p), current.u)
        knots = np.concatenate([np.full(p + 1, u0), inner, np.full(p + 1, um)])
        trial = None
        if knots.size - p - 1 >= problem.minimum_control_points:
            trial = _evaluate(ctx, knots, current.u, correct=False)
        if trial is None or trial.violation > 1.0:
            low = n
            continue
        current, high = trial, min(n, trial.lower.n_control_points)
        iteration += 1
        _note(ctx, progress, _record(iteration, current, reason="knot redistribution"))
    return current, iteration


def _correct(ctx: _Context, current: _Pass) -> _Pass | None:
    """Step 3: project the points on the converged fit (Eq. 3.48-3.53) and refit there, while that
    lowers the violation; the last pass that holds every check (its parameters are foot points of
    the fit before it), or None when the first correction does not."""
    best = None
    u, last = current.u, current.violation
    for _ in range(CORRECTIONS):
        trial = _evaluate(ctx, current.lower.knots, u, correct=True)
        if trial.violation > 1.0 or trial.violation > (1.0 - IMPROVEMENT) * last:
            break
        best, u, last = trial, trial.u_next, trial.violation
    return best


def _note(ctx: _Context, progress, record: IterationRecord) -> None:
    ctx.history.append(record)
    if progress is not None:
        progress(record)


# Knot removal: a knot is tried when its bound (knot_removal) plus the error its neighbourhood
# has already used stays below this many tolerances (the refit does better than the bound).
REMOVAL_REACH = 1.5
REMOVAL_ROUNDS = 12


def _local_use(problem: FitProblem, p: _Pass, knots: np.ndarray) -> np.ndarray:
    """For every interior knot: the largest normalized error of the points and spans within
    p + 1 knot spans of it (the part of the curve its removal changes), shape (len(knots),)."""
    deg = problem.degree
    e = p.e / problem.tol_position
    if p.theta is not None and problem.tol_orientation is not None:
        e = np.maximum(e, p.theta / problem.tol_orientation)
    if p.deviation is not None:
        e = np.maximum(e, np.concatenate([p.deviation.span_violation, [0.0]]))
    breaks = np.unique(p.lower.knots)
    span = np.clip(np.searchsorted(breaks, p.u, side="right") - 1, 0, breaks.size - 2)
    per_span = np.zeros(breaks.size - 1)
    np.maximum.at(per_span, span, e)
    padded = np.concatenate([np.zeros(deg + 1), per_span, np.zeros(deg + 1)])
    window = np.max(np.stack([padded[k: k + per_span.size] for k in range(2 * deg + 3)]), axis=0)
    at = np.searchsorted(breaks, knots)                       # knot = breaks[at]: spans at - 1 and at
    return np.maximum(window[np.clip(at - 1, 0, per_span.size - 1)], window[np.clip(at, 0, per_span.size - 1)])


def _removal_candidates(problem: FitProblem, p: _Pass, blocked: set) -> list[float]:
    """Knots worth a removal trial, most promising first, mutually more than p + 1 knots apart."""
    values, bound = removal_bounds(p.lower)
    if not values.size:
        return []
    cost = bound / problem.tol_position
    if p.upper is not None and problem.tol_orientation is not None:
        cost = np.maximum(cost, removal_bounds(p.upper)[1] / (problem.tool_axis_length * problem.tol_orientation))
    estimate = _local_use(problem, p, values) + cost
    index = np.searchsorted(np.unique(p.lower.knots), values)
    taken = np.zeros(index.max() + problem.degree + 3, dtype=bool)
    picked = []
    for k in np.argsort(estimate, kind="stable"):
        v = float(values[k])
        if estimate[k] > REMOVAL_REACH:
            break
        lo, hi = max(index[k] - problem.degree - 1, 0), index[k] + problem.degree + 2
        if v in blocked or taken[lo:hi].any():
            continue
        taken[index[k]] = True
        picked.append(v)
    return picked


def _without(knots: np.ndarray, values) -> np.ndarray:
    return knots[~np.isin(knots, np.asarray(values))]


def _remove(ctx: _Context, current: _Pass, iteration: int, progress):
    """Take out the knots a converged fit does not need, refitting and checking after each try."""
    problem = ctx.problem
    blocked: set = set()
    for _ in range(REMOVAL_ROUNDS):
        if current.lower.n_control_points <= problem.minimum_control_points:
            break
        batch = _removal_candidates(problem, current, blocked)
        room = current.lower.n_control_points - problem.minimum_control_points
        batch = batch[:room]
        if not batch:
            break
        accepted = None
        while batch:
            trial = _evaluate(ctx, _without(current.lower.knots, batch), current.u, correct=not problem.scale_free)
            if trial.violation <= 1.0:
                accepted = trial
                break
            if len(batch) == 1:
                blocked.add(batch[0])
                break
            batch = batch[: len(batch) // 2]
        if accepted is None:
            continue
        iteration += 1
        current = accepted
        _note(ctx, progress, _record(iteration, current, reason="knot removal", removed=batch))
    return current, iteration


def _summary(problem: FitProblem, p: _Pass) -> str:
    parts = [f"{p.lower.n_control_points} control points", f"max point error {p.e.max():.6g} mm"]
    if p.Q is not None:
        parts.append(f"chord-error sum {p.Q.sum():.6g}")
    if p.theta is not None:
        parts.append(f"max orientation error {p.theta.max():.6g} rad")
    if p.deviation is not None:
        parts.append(f"max deviation between points {max(p.deviation.curve_to_polyline, p.deviation.polyline_to_curve):.6g} mm")
    return ", ".join(parts)


def _result(problem: FitProblem, p: _Pass, status: FitStatus, message: str, history, start, initial,
            where=None) -> FitResult:
    rows = problem.polyline.data_rows
    e = p.e[rows]
    theta = None if p.theta is None else p.theta[rows]
    M = rows.size - 1
    length = arc_length(p.lower, eps=1e-8).length  # the thesis' 'true length' eps; documents redo it finer
    d = p.deviation
    report = FitReport(
        status=status.value, message=message, degree=problem.degree, points=M + 1,
        control_points=p.lower.n_control_points, initial_control_points=int(initial),
        iterations=len(history) - 1, max_error=float(p.e.max()), mean_error=float(e.sum() / max(M - 1, 1)),
        chord_error_sum=float(p.Q.sum()),
        max_orientation_error=None if p.theta is None else float(p.theta.max()), length=float(length),
        closed=problem.closed,
        tolerances={"position_mm": problem.tol_position, "chord_error_sum": problem.tol_chord,
                    "orientation_rad": problem.tol_orientation},
        weights={"gamma": problem.weights.gamma, "beta": problem.weights.beta, "alpha": problem.weights.alpha},
        tool_axis_length=problem.tool_axis_length if problem.orientation is not None else None,
        elapsed_s=time.perf_counter() - start, history=tuple(history), seam=_seam(problem, p),
        dropped_points=problem.dropped_points, source=problem.source,
        max_deviation=None if d is None else d.curve_to_polyline,
        max_polyline_deviation=None if d is None else d.polyline_to_curve,
        max_axis_deviation=None if d is None else d.axis_deviation,
        max_allowance=float(problem.polyline.allowance.max(initial=0.0)),
        weighting="scale_free" if problem.scale_free else "thesis", where=where)
    return FitResult(status=status, tool_tip=p.lower, tool_axis_top=p.upper, parameters=p.u[rows], point_errors=e,
                     chord_errors=p.Q, orientation_errors=theta, report=report, deviation=d,
                     polyline=problem.polyline, row_parameters=p.u)
