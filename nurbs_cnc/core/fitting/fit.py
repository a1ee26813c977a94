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

import math
import numbers
from dataclasses import dataclass, fields, replace
from typing import Callable

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting.constraints import (DerivativeConstraint, PositionConstraint, TangentConstraint,
                                                validate_constraints)
from nurbs_cnc.core.fitting.knot_vector import initial_control_point_count
from nurbs_cnc.core.fitting.lower_spline import ObjectiveWeights
from nurbs_cnc.core.fitting.parameters import chord_lengths
from nurbs_cnc.core.fitting.result import FitResult, IterationRecord
from nurbs_cnc.core.fitting.tolerance_loop import FitProblem, run_tolerance_loop
from nurbs_cnc.core.settings import Setting

__all__ = ["FitOptions", "fit_toolpath", "prepare_problem"]

MAX_DEGREE = 9

# The fit's settings (nurbs_cnc.core.settings): the fitter node's parameters and the `fit` flags.
# FitOptions.__post_init__ keeps its own checks (their messages name the thesis' reasons); a test
# holds them to these declarations (test/core/fitting/test_fit_settings.py).
_NOT_CHECKED = "not checked"
DEGREE = Setting("degree", int, 3, "spline degree p (3: cubic)", low=1, high=MAX_DEGREE)
TOL_POSITION = Setting("tol_position", float, 0.02, "largest point error e_max (Eq. 3.53)", unit="mm", low=0.0,
                       low_open=True, unset=0.0, unset_means=_NOT_CHECKED)
TOL_CHORD = Setting("tol_chord", float, 0.005, "allowed chord-error sum (Eq. 3.55), mm times parameter units over "
                    "[0, 1]", low=0.0, low_open=True, unset=0.0, unset_means=_NOT_CHECKED)
TOL_ORIENTATION = Setting("tol_orientation", float, 0.001, "largest orientation error e_theta_max (Eq. 3.54; "
                          "ignored for 3-axis data)", unit="rad", low=0.0, low_open=True, unset=0.0,
                          unset_means=_NOT_CHECKED)
GAMMA = Setting("gamma", float, 1.0, "weight of the point error (Eq. 3.66)", low=0.0, low_open=True)
BETA = Setting("beta", float, 1.0e3, "weight of the chord error (Eq. 3.66)", low=0.0)
ALPHA = Setting("alpha", float, 1.0e-8, "weight of the jerk objective (Eq. 3.66); scale-dependent: lower it for "
                "long paths or tight turns", low=0.0)
MAX_CONTROL_POINTS = Setting("max_control_points", int, None, "cap on the control points", low=2, unset=0,
                             unset_means="the number of data points")
INITIAL_CONTROL_POINTS = Setting("initial_control_points", int, None, "control points the fit starts from", low=2,
                                 unset=0, unset_means="floor((M + 1) / 20) + 1 (Sec. 3.4.1)")
TOOL_AXIS_LENGTH = Setting("tool_axis_length", float, 10.0, "H of Eq. 3.47: how far along the tool axis the "
                           "upper spline runs", unit="mm", low=0.0, low_open=True)
CLOSED = Setting("closed", str, None, "closed path (C2 seam); auto: when the last point equals the first",
                 words={"auto": None, "yes": True, "no": False})
CLOSED_TOL = Setting("closed_tol", float, 1e-6, "first and last points this close close the path (closed: auto)",
                     unit="mm", low=0.0, low_open=True)
START_CONTINUITY = Setting("start_continuity", int, 2, "derivatives fixed at the start and at a closed path's "
                           "seam (Eq. 3.20-3.21)", low=0, high=2)
DUPLICATES = Setting("duplicates", str, "reject", "a point repeating its predecessor: reject the input or drop "
                     "the point", choices=("reject", "drop"))
DUPLICATE_TOL = Setting("duplicate_tol", float, 1e-9, "a chord this short repeats a point", unit="mm", low=0.0)
INSERTIONS_PER_ITERATION = Setting("insertions_per_iteration", int, None, "nodes added per pass of the tolerance "
                                   "loop", low=1, unset=0, unset_means="1 below 100 control points (the thesis), "
                                   "else up to 10 % of the count")
END_TANGENT = Setting("end_tangent", bool, False, "open paths: fix C'(u_m) too, estimated from the last points "
                      "as the start's derivatives are (Eq. 3.20-3.21)")
DERIVATIVE_WINDOW = Setting("derivative_window", int, 7, "points used to estimate the start (and end) "
                            "derivatives", low=4)


@dataclass(frozen=True)
class FitOptions:
    """Settings of :func:`fit_toolpath`; defaults are the thesis' (Sec. 3.4.4).

    Attributes
    ----------
    degree : int
        p, 1..9 (3: cubic).
    tol_position : float or None
        e_max, the largest point error allowed (Eq. 3.53), mm. None: not checked.
    tol_chord : float or None
        The allowed chord-error sum (Eq. 3.55), mm times parameter units over [0, 1]. None: not checked.
    tol_orientation : float or None
        e_theta_max (Eq. 3.54), rad. Ignored for 3-axis data.
    gamma, beta, alpha : float >= 0
        Weights of the point error, chord error and jerk objectives (Eq. 3.66); gamma > 0.
    max_control_points : int or None
        The cap; None: the number of data points.
    initial_control_points : int or None
        None: floor((M + 1) / 20) + 1 (Sec. 3.4.1).
    tool_axis_length : float
        H of Eq. 3.47, mm (> 0): how far along the tool axis the upper spline runs.
    closed : bool or None
        None: closed when the first and last points coincide (within ``closed_tol`` mm).
    start_continuity : int
        Derivatives fixed at the start (and at the seam of a closed path): 0, 1 or 2 (the thesis).
    duplicates : 'reject' or 'drop'
        What to do with a point that repeats its predecessor (a zero chord, within ``duplicate_tol`` mm).
    insertions_per_iteration : int or None
        Nodes added per pass of the tolerance loop; None: 1 below 100 control points (the thesis),
        else up to 10 % of the current count.
    constraints : tuple
        PositionConstraint / DerivativeConstraint / TangentConstraint at data-point indices of the
        input (before any dropping; a negative index counts from the end).
    end_tangent : bool
        Open paths: also fix C'(u_m) (end continuity 1: the last two control points), estimated
        from the last ``derivative_window`` points as the start's derivatives are (Eq. 3.20-3.21). Over many passes
        of parameter correction a free last span's parameter speed can sink (to 0.2 of the
        chord-length speed on the fan example), and every interpolator's error then gathers there.
    derivative_window : int
        Points used to estimate the start derivatives (>= 4).
    """

    degree: int = DEGREE.field()
    tol_position: float | None = TOL_POSITION.field()
    tol_chord: float | None = TOL_CHORD.field()
    tol_orientation: float | None = TOL_ORIENTATION.field()
    gamma: float = GAMMA.field()
    beta: float = BETA.field()
    alpha: float = ALPHA.field()
    max_control_points: int | None = MAX_CONTROL_POINTS.field()
    initial_control_points: int | None = INITIAL_CONTROL_POINTS.field()
    tool_axis_length: float = TOOL_AXIS_LENGTH.field()
    closed: bool | None = CLOSED.field()
    closed_tol: float = CLOSED_TOL.field()
    start_continuity: int = START_CONTINUITY.field()
    duplicates: str = DUPLICATES.field()
    duplicate_tol: float = DUPLICATE_TOL.field()
    insertions_per_iteration: int | None = INSERTIONS_PER_ITERATION.field()
    constraints: tuple = ()        # text form: nurbs_cnc.io.constraint_spec (CONSTRAINTS)
    end_tangent: bool = END_TANGENT.field()
    derivative_window: int = DERIVATIVE_WINDOW.field()

    def __post_init__(self):
        _integer(self.degree, "degree", 1, MAX_DEGREE)
        for name in ("tol_position", "tol_chord", "tol_orientation"):
            value = getattr(self, name)
            if value is not None:
                _positive(value, name)
        for name in ("gamma", "beta", "alpha"):
            _non_negative(getattr(self, name), name)
        if not self.gamma > 0:
            raise InputError(f"gamma = {self.gamma!r} must be > 0 (the point-error weight keeps the fit on the data)")
        _positive(self.tool_axis_length, "tool_axis_length")
        _positive(self.closed_tol, "closed_tol")
        _non_negative(self.duplicate_tol, "duplicate_tol")
        if self.max_control_points is not None:
            _integer(self.max_control_points, "max_control_points", 2)
        if self.initial_control_points is not None:
            _integer(self.initial_control_points, "initial_control_points", 2)
        if self.insertions_per_iteration is not None:
            _integer(self.insertions_per_iteration, "insertions_per_iteration", 1)
        _integer(self.start_continuity, "start_continuity", 0, 2)
        _integer(self.derivative_window, "derivative_window", 4)
        if self.duplicates not in ("reject", "drop"):
            raise InputError(f"duplicates = {self.duplicates!r} must be 'reject' or 'drop'")
        if not isinstance(self.end_tangent, (bool, np.bool_)):
            raise InputError(f"end_tangent = {self.end_tangent!r} must be True or False")
        if self.closed not in (None, True, False):
            raise InputError(f"closed = {self.closed!r} must be True, False or None (auto)")
        for c in self.constraints:
            if not isinstance(c, (PositionConstraint, DerivativeConstraint, TangentConstraint)):
                raise InputError(f"constraints must be PositionConstraint, DerivativeConstraint or TangentConstraint, "
                                 f"got {type(c).__name__}")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


def _number(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{name} = {value!r} must be finite")
    return value


def _positive(value, name: str) -> None:
    if not _number(value, name) > 0:
        raise InputError(f"{name} = {value!r} must be > 0")


def _non_negative(value, name: str) -> None:
    if not _number(value, name) >= 0:
        raise InputError(f"{name} = {value!r} must be >= 0")


def _integer(value, name: str, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        accepted = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise InputError(f"{name} = {value} is outside the accepted range {accepted}")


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

    start_order = min(options.start_continuity, p)
    if options.end_tangent and closed:
        raise InputError("end_tangent is for open paths: a closed path's seam already carries the start's "
                         f"C^{start_order} conditions")
    end_order = start_order if closed else int(options.end_tangent)
    n_fixed = start_order + 1 + end_order + 1
    n_points = q.shape[0]
    minimum = max(p + 1, n_fixed + 1)
    if n_points < minimum:
        raise InputError(f"{n_points} points are too few for a degree-{p} fit with C^{start_order} "
                         f"{'seam' if closed else 'start'}: at least {minimum} are needed "
                         f"(or lower start_continuity)")
    cap = n_points if options.max_control_points is None else options.max_control_points
    if cap > n_points:
        raise InputError(f"max_control_points = {cap} exceeds the {n_points} data points")
    initial = initial_control_point_count(n_points) if options.initial_control_points is None \
        else options.initial_control_points
    initial = max(initial, minimum)
    if initial > cap:
        raise InputError(f"the fit starts with {initial} control points, above max_control_points = {cap} "
                         f"(at least {minimum} are needed for degree {p})")

    constraints = []
    for c in options.constraints:
        if not (isinstance(c.index, (int, np.integer)) and not isinstance(c.index, bool)
                and -keep.size <= c.index < keep.size):
            raise InputError(f"constraint index {c.index!r} must be a point index in [0, {keep.size - 1}] "
                             f"(or counted from the end, [-{keep.size}, -1])")
        index = int(c.index) % keep.size
        if not keep[index]:
            raise InputError(f"constraint at point {index}: the point was dropped as a duplicate")
        constraints.append(replace(c, index=int(index_map[index])))
    constraints = validate_constraints(constraints, n_points, q.shape[1], start_order=start_order,
                                       end_order=end_order)
    # The constraints need free control points: d (n + 1 - n_fixed) unknowns must exceed their rows.
    rows = sum(q.shape[1] - 1 if isinstance(c, TangentConstraint) else q.shape[1] for c in constraints)
    if rows:
        needed = n_fixed + -(-rows // q.shape[1]) + 1
        if needed > min(cap, n_points):
            raise InputError(f"the {len(constraints)} constraint(s) need at least {needed} control points; "
                             f"the cap is {min(cap, n_points)}")
        initial = max(initial, needed)
    return FitProblem(
        q=q, orientation=O, closed=closed, degree=p,
        weights=ObjectiveWeights(gamma=float(options.gamma), beta=float(options.beta), alpha=float(options.alpha)),
        tol_position=options.tol_position, tol_chord=options.tol_chord,
        tol_orientation=options.tol_orientation if O is not None else None,
        initial_control_points=int(initial), max_control_points=int(cap),
        tool_axis_length=float(options.tool_axis_length), start_order=start_order, end_order=end_order,
        derivative_window=options.derivative_window, constraints=constraints,
        insertions=options.insertions_per_iteration, dropped_points=dropped, source=source,
        upper_closed=upper_closed)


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
