"""The one call of the fitter: ``fit_toolpath(cl, options) -> FitResult`` (thesis Ch. 3).

    from nurbs_cnc.core.fitting import FitOptions, fit_toolpath
    result = fit_toolpath(cl, FitOptions(tol_position=0.02, tol_orientation=1e-3))
    if result.ok:
        doc = toolpath_document.from_fit(result)   # nurbs_cnc.io: the versioned JSON document
    result.report.control_points, result.report.max_error, result.report.history

``cl`` is a CLData (``positions`` (M + 1, 3) mm, ``tool_axes`` (M + 1, 3) or None), a
``(positions, tool_axes)`` pair, or a positions array. 3-axis data (no tool axes) give a single
spline. All input checks happen here, before any fitting, and name the offending point or option.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting.constraints import TangentConstraint, validate_constraints
from nurbs_cnc.core.fitting.knot_vector import initial_control_point_count
from nurbs_cnc.core.fitting.lower_spline import ObjectiveWeights
from nurbs_cnc.core.fitting.options import FitOptions
from nurbs_cnc.core.fitting.parameters import chord_lengths
from nurbs_cnc.core.fitting.polyline import cl_polyline
from nurbs_cnc.core.fitting.result import FitResult, IterationRecord
from nurbs_cnc.core.fitting.tolerance_loop import FitProblem, run_tolerance_loop

__all__ = ["FitOptions", "fit_toolpath", "prepare_problem"]


def _as_points(cl) -> tuple[np.ndarray, np.ndarray | None, str]:
    if hasattr(cl, "positions"):
        return cl.positions, getattr(cl, "tool_axes", None), str(getattr(cl, "source_id", "") or "")
    if isinstance(cl, tuple) and len(cl) == 2:
        return cl[0], cl[1], ""
    return cl, None, ""


def _check_array(values, name: str, width: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.array(values, dtype=float)
    except (TypeError, ValueError) as error:
        raise InputError(f"{name} must be an array of numbers: {error}") from None
    if a.ndim != 2 or a.shape[1] not in width:
        raise InputError(f"{name} must have shape (M + 1, {' or '.join(map(str, width))}), got {a.shape}")
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        k, j = bad[0]
        raise InputError(f"{name}: point {k} coordinate {'xyz'[j] if j < 3 else j} = {float(a[k, j])!r} is not finite")
    return a


def prepare_problem(cl, options: FitOptions) -> FitProblem:
    """Validate the data against the options and build the loop's :class:`FitProblem`."""
    positions, axes, source = _as_points(cl)
    q = _check_array(positions, "positions", (2, 3))
    O = None
    if axes is not None:
        O = _check_array(axes, "tool axes", (3,))
        if q.shape[1] != 3:
            raise InputError("tool axes need 3-D positions")
        if O.shape[0] != q.shape[0]:
            raise InputError(f"{O.shape[0]} tool axes for {q.shape[0]} positions; expected one per point")
        norm = np.linalg.norm(O, axis=1)
        zero = np.flatnonzero(norm <= 1e-12)
        if zero.size:
            raise InputError(f"tool axis of point {zero[0]} is zero ({O[zero[0]].tolist()}); it must have a direction")
        O = O / norm[:, None]
    p = options.degree
    if q.shape[0] < p + 1:
        raise InputError(f"{q.shape[0]} points are fewer than degree + 1 = {p + 1}; "
                         f"a degree-{p} fit needs at least {p + 1}")

    # Zero chords (Eq. 3.32 would repeat a parameter).
    keep = np.ones(q.shape[0], dtype=bool)
    d = chord_lengths(q)
    repeated = np.flatnonzero(d <= options.duplicate_tol) + 1
    if repeated.size:
        if options.duplicates == "reject":
            k = int(repeated[0])
            raise InputError(f"point {k} repeats point {k - 1} (chord {d[k - 1]:.3g} mm <= "
                             f"{options.duplicate_tol:g} mm; "
                             f"{repeated.size} zero chord(s) in all, first at points {k - 1}-{k}); "
                             f"drop them with duplicates='drop' (nurbs-cnc fit --duplicates drop)")
        keep[repeated] = False
    index_map = np.cumsum(keep) - 1
    dropped = tuple(int(k) for k in np.flatnonzero(~keep))
    q = q[keep]
    if O is not None:
        O = O[keep]
    if q.shape[0] < p + 1:
        raise InputError(f"{q.shape[0]} distinct points remain after dropping {len(dropped)} duplicate(s): "
                         f"fewer than degree + 1 = {p + 1}")

    gap = float(np.linalg.norm(q[-1] - q[0]))
    if options.closed is None:
        closed = gap <= options.closed_tol and q.shape[0] > 3
    else:
        closed = bool(options.closed)
        if closed and gap > options.closed_tol:
            raise InputError(f"closed = True but the last point is {gap:.6g} mm from the first "
                             f"(closed_tol = {options.closed_tol:g} mm); a closed path must end where it starts")
    if closed:
        q[-1] = q[0]
    upper_closed = bool(closed and O is not None and np.arccos(np.clip(O[0] @ O[-1], -1, 1)) <= 1e-6)
    polyline = cl_polyline(q, O, closed=closed, tol=options.tol_position or 0.0,
                           resample_long_spans=options.resample_long_spans)
    rows = polyline.data_rows

    start_order = min(options.start_continuity, p)
    if options.end_tangent and closed:
        raise InputError("end_tangent is for open paths: a closed path's seam already carries the start's "
                         f"C^{start_order} conditions")
    end_order = start_order if closed else int(options.end_tangent)
    periodic = min(2, p - 1) if closed and start_order == 0 else 0
    n_fixed = start_order + 1 + end_order + 1
    n_points = q.shape[0]
    minimum = max(p + 1, n_fixed + 1 + periodic)
    if n_points < minimum:
        raise InputError(f"{n_points} points are too few for a degree-{p} fit with C^{max(start_order, periodic)} "
                         f"{'seam' if closed else 'start'}: at least {minimum} are needed "
                         f"(or lower start_continuity)")
    n_rows = polyline.points.shape[0]  # the data and the samples of straight spans
    cap = n_rows if options.max_control_points is None else options.max_control_points
    if cap > n_rows:
        raise InputError(f"max_control_points = {cap} exceeds the {n_rows} data points"
                         + (f" (with {n_rows - n_points} samples of straight spans)" if n_rows > n_points else ""))
    initial = options.initial_control_points
    if initial is None and options.knot_placement == "averaged":
        initial = initial_control_point_count(polyline.points.shape[0])
    if initial is not None:
        initial = max(initial, minimum)
        if initial > cap:
            raise InputError(f"the fit starts with {initial} control points, above max_control_points = {cap} "
                             f"(at least {minimum} are needed for degree {p})")
    if cap < minimum:
        raise InputError(f"max_control_points = {cap} is below the {minimum} control points a degree-{p} fit "
                         f"with these end conditions needs")

    constraints = []
    for c in options.constraints:
        if not (isinstance(c.index, (int, np.integer)) and not isinstance(c.index, bool)
                and -keep.size <= c.index < keep.size):
            raise InputError(f"constraint index {c.index!r} must be a point index in [0, {keep.size - 1}] "
                             f"(or counted from the end, [-{keep.size}, -1])")
        index = int(c.index) % keep.size
        if not keep[index]:
            raise InputError(f"constraint at point {index}: the point was dropped as a duplicate")
        constraints.append(replace(c, index=int(rows[index_map[index]])))
    constraints = validate_constraints(constraints, polyline.points.shape[0], q.shape[1], start_order=start_order,
                                       end_order=end_order)
    # The constraints need free control points: d (n + 1 - n_fixed) unknowns must exceed their rows.
    rows_needed = sum(q.shape[1] - 1 if isinstance(c, TangentConstraint) else q.shape[1] for c in constraints)
    if rows_needed:
        needed = n_fixed + -(-rows_needed // q.shape[1]) + 1 + periodic
        if needed > cap:
            raise InputError(f"the {len(constraints)} constraint(s) need at least {needed} control points; "
                             f"the cap is {cap}")
        minimum = max(minimum, needed)
        if initial is not None:
            initial = max(initial, needed)
    return FitProblem(
        polyline=polyline, closed=closed, degree=p,
        weights=ObjectiveWeights(gamma=float(options.gamma), beta=float(options.beta), alpha=float(options.alpha)),
        tol_position=options.tol_position, tol_chord=options.tol_chord,
        tol_orientation=options.tol_orientation if O is not None else None,
        initial_control_points=None if initial is None else int(initial), max_control_points=int(cap),
        tool_axis_length=float(options.tool_axis_length), start_order=start_order, end_order=end_order,
        periodic=periodic, derivative_window=options.derivative_window, constraints=constraints,
        insertions=options.insertions_per_iteration, dropped_points=dropped, source=source,
        upper_closed=upper_closed, scale_free=options.weighting == "scale_free", remove_knots=options.remove_knots,
        minimum_control_points=int(minimum), n_data=int(n_points))


def fit_toolpath(cl, options: FitOptions | None = None, *,
                 progress: Callable[[IterationRecord], bool | None] | None = None, **overrides) -> FitResult:
    """Fit the double-spline toolpath to CL data (thesis Sec. 3.3-3.4, Fig. 3.9).

    Parameters
    ----------
    cl : CLData, (positions, tool_axes) or positions
        positions (M + 1, 3) (or (M + 1, 2) for planar data) in mm; tool_axes (M + 1, 3), any
        non-zero length, or None.
    options : FitOptions, optional
    progress : callable, optional
        Called with the IterationRecord of every pass; return False to cancel.
    **overrides
        FitOptions fields replacing those of ``options``.

    Returns
    -------
    FitResult
        ``status`` CONVERGED when every tolerance holds, else MAX_CONTROL_POINTS (or CANCELLED) with
        the best fit reached; ``result.raise_for_status()`` turns that into a ConvergenceError.

    Raises
    ------
    InputError
        for bad data or options, before any fitting (see :func:`prepare_problem`).
    """
    options = options or FitOptions()
    if overrides:
        unknown = sorted(set(overrides) - set(FitOptions.field_names()))
        if unknown:
            raise InputError(f"unknown fit option(s) {unknown}; options: {list(FitOptions.field_names())}")
        options = replace(options, **overrides)
    return run_tolerance_loop(prepare_problem(cl, options), progress)
