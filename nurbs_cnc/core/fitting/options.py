"""The settings of :func:`nurbs_cnc.core.fitting.fit_toolpath`: :class:`FitOptions`, one declared
setting per field (nurbs_cnc.core.settings), plus the text form of its constraints.

Light on purpose (no numpy, no scipy): every node declares its parameters from the settings, and
the fitter does so before it imports the fit itself (start-up time).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.settings import Setting

__all__ = ["CONSTRAINTS", "FitOptions", "MAX_DEGREE"]

MAX_DEGREE = 9

# The fit's settings: the fitter node's parameters and the `fit` flags. FitOptions.__post_init__
# keeps its own checks (their messages name the thesis' reasons); test/core/test_settings.py holds
# them to these declarations at every bound.
_NOT_CHECKED = "not checked"
DEGREE = Setting("degree", int, 3, "spline degree p (3: cubic)", low=1, high=MAX_DEGREE)
TOL_POSITION = Setting("tol_position", float, 0.02, "largest point error e_max (Eq. 3.53)", unit="mm", low=0.0,
                       low_open=True, unset=0.0, unset_means=_NOT_CHECKED)
TOL_CHORD = Setting("tol_chord", float, None, "allowed chord-error sum (Eq. 3.55), mm times parameter units over "
                    "[0, 1] (the thesis: 0.005); the safety check bounds the deviation from the polyline "
                    "instead", low=0.0, low_open=True, unset=0.0, unset_means=_NOT_CHECKED)
TOL_ORIENTATION = Setting("tol_orientation", float, 0.001, "largest orientation error e_theta_max (Eq. 3.54; "
                          "ignored for 3-axis data)", unit="rad", low=0.0, low_open=True, unset=0.0,
                          unset_means=_NOT_CHECKED)
GAMMA = Setting("gamma", float, 1.0, "weight of the point error (Eq. 3.66)", low=0.0, low_open=True)
BETA = Setting("beta", float, 0.0, "weight of the chord error (Eq. 3.66; the thesis: 1e3)", low=0.0)
ALPHA = Setting("alpha", float, 1.0e-4, "weight of the jerk objective (Eq. 3.66); with weighting scale_free "
                "dimensionless (it smooths over about alpha^(1/6) data spacings), as printed with thesis "
                "(the thesis: 1e-8)", low=0.0)
WEIGHTING = Setting("weighting", str, "scale_free", "how the terms of Eq. 3.66 are normalized: scale_free (means "
                    "over points and chords, the jerk weighted by the data spacing^5) or thesis (as printed)",
                    choices=("scale_free", "thesis"))
MAX_CONTROL_POINTS = Setting("max_control_points", int, None, "cap on the control points", low=2, unset=0,
                             unset_means="the number of data points")
INITIAL_CONTROL_POINTS = Setting("initial_control_points", int, None, "control points the fit starts from "
                                 "(averaged knots, Eq. 3.33-3.35)", low=2, unset=0,
                                 unset_means="from knot_placement")
KNOT_PLACEMENT = Setting("knot_placement", str, "adaptive", "the initial knots when initial_control_points is "
                         "unset: adaptive (from the data's turning) or averaged (floor((M + 1) / 20) + 1 control "
                         "points, Sec. 3.4.1)", choices=("adaptive", "averaged"))
REMOVE_KNOTS = Setting("remove_knots", bool, True, "remove the knots the tolerances do not need after convergence "
                       "(the thesis' loop only inserts)")
RESAMPLE_LONG_SPANS = Setting("resample_long_spans", bool, True, "interior samples on long straight spans, so that "
                              "a straight line stays straight")
TOOL_AXIS_LENGTH = Setting("tool_axis_length", float, 10.0, "H of Eq. 3.47: how far along the tool axis the "
                           "upper spline runs", unit="mm", low=0.0, low_open=True)
CLOSED = Setting("closed", str, None, "closed path (C2 seam); auto: when the last point equals the first",
                 words={"auto": None, "yes": True, "no": False})
CLOSED_TOL = Setting("closed_tol", float, 1e-6, "first and last points this close close the path (closed: auto)",
                     unit="mm", low=0.0, low_open=True)
START_CONTINUITY = Setting("start_continuity", int, 0, "derivatives fixed at the start from the data and at a "
                           "closed path's seam (Eq. 3.20-3.21; the thesis: 2); with 0 a closed path's seam is C2 by "
                           "equality of the ends", low=0, high=2)
DUPLICATES = Setting("duplicates", str, "reject", "a point repeating its predecessor: reject the input or drop "
                     "the point", choices=("reject", "drop"))
DUPLICATE_TOL = Setting("duplicate_tol", float, 1e-9, "a chord this short repeats a point", unit="mm", low=0.0)
INSERTIONS_PER_ITERATION = Setting("insertions_per_iteration", int, None, "nodes added per pass of the tolerance "
                                   "loop (the thesis: 1)", low=1, unset=0, unset_means="up to a quarter of the "
                                   "control points, in the knot spans that violate")
END_TANGENT = Setting("end_tangent", bool, False, "open paths: fix C'(u_m) too, estimated from the last points "
                      "as the start's derivatives are (Eq. 3.20-3.21)")
DERIVATIVE_WINDOW = Setting("derivative_window", int, 7, "points used to estimate the start (and end) "
                            "derivatives", low=4)


@dataclass(frozen=True)
class FitOptions:
    """Settings of :func:`fit_toolpath`. The defaults are for real CL data of any size and density;
    ``FitOptions.thesis()`` gives the thesis' own method and settings (Sec. 3.4.4).

    What the defaults change against the thesis, and why (each keeps the thesis' equation and
    option, reachable by value):

    * ``weighting = 'scale_free'``: the terms of Eq. 3.66 are means over the points and chords and
      the jerk is weighted by the local data spacing^5 (:mod:`.lower_spline`), so gamma = 1,
      beta and alpha mean the same on a 10 mm and a 2 m path, at 50 and 50 000 points. As printed
      the jerk term grows with L^5: alpha = 1e-8 holds the 300-point toolpath 1 but rounds the
      fan's turns by 2 mm.
    * ``tol_chord = None``: the chord-error sum (Eq. 3.55) is a mean distance from the chords,
      which a faithful curve through sparse points on a curve exceeds by its sagitta (the
      spiral's 100 points: ~0.02 against 0.005). The safety check (:mod:`.deviation`) bounds the
      largest distance from the polyline instead, with the sagitta allowed for.
    * ``start_continuity = 0``: the start's C', C'' estimated from the first points
      (Eq. 3.20-3.21) pull the fit off noisy or sharply starting data; only the end points are
      fixed, and a closed path's seam is made C2 by equality of the end derivatives (no estimate).
    * ``knot_placement = 'adaptive'``: the initial knots come from the data's turning (few on
      straight or gently curved stretches) instead of the 5 % rule with averaged knots (Eq. 3.33-
      3.35), which sets 501 control points for 10 000 points of toolpath 1 (FITPACK needs 16).
    * ``remove_knots = True``: after convergence the loop takes out the knots the tolerances do not
      need (:mod:`.knot_removal`): the thesis' loop only inserts.
    * ``insertions_per_iteration = None``: per pass up to a quarter more control points, one per
      violating knot span at the worst places (the thesis: one per pass).
    * ``resample_long_spans = True``: long straight spans get interior samples on the chord, so a
      straight line stays straight (:mod:`.polyline`).
    * the loop's order (with ``remove_knots``): knots are chosen at the chord-length parameters,
      redistributed and counted down, and the parameters corrected (Eq. 3.48-3.53) only on a
      converged fit (:mod:`.tolerance_loop`): correcting on every pass inserts knots for the
      parameters' errors.

    Attributes
    ----------
    degree : int
        p, 1..9 (3: cubic).
    tol_position : float or None
        e_max, the largest point error allowed (Eq. 3.53), mm; also the base of the deviation
        allowed between the points (the safety rule). None: not checked.
    tol_chord : float or None
        The allowed chord-error sum (Eq. 3.55), mm times parameter units over [0, 1]. None: not checked.
    tol_orientation : float or None
        e_theta_max (Eq. 3.54), rad, at the points and between them. Ignored for 3-axis data.
    gamma, beta, alpha : float >= 0
        Weights of the point error, chord error and jerk objectives (Eq. 3.66); gamma > 0.
        Dimensionless with ``weighting = 'scale_free'`` (alpha: the jerk term smooths over about
        alpha^(1/6) data spacings); as printed with 'thesis'.
    weighting : 'scale_free' or 'thesis'
        How the terms of Eq. 3.66 are normalized (see above).
    max_control_points : int or None
        The cap; None: the number of data points (with the samples of straight spans).
    initial_control_points : int or None
        The start count with averaged knots (Eq. 3.33-3.35); None: from ``knot_placement``.
    knot_placement : 'adaptive' or 'averaged'
        The initial knot vector when ``initial_control_points`` is None: from the data's turning,
        or averaged knots with floor((M + 1) / 20) + 1 control points (Sec. 3.4.1).
    remove_knots : bool
        Remove unneeded knots after convergence.
    resample_long_spans : bool
        Interior samples on long straight spans.
    tool_axis_length : float
        H of Eq. 3.47, mm (> 0): how far along the tool axis the upper spline runs.
    closed : bool or None
        None: closed when the first and last points coincide (within ``closed_tol`` mm).
    start_continuity : int
        Derivatives fixed at the start from the data (and at the seam of a closed path): 0, 1 or 2
        (the thesis). With 0 a closed path's seam is C^min(2, p-1) by equality of the ends.
    duplicates : 'reject' or 'drop'
        What to do with a point that repeats its predecessor (a zero chord, within ``duplicate_tol`` mm).
    insertions_per_iteration : int or None
        Nodes added per pass of the tolerance loop; None: up to a quarter of the current count, one
        per violating knot span (worst first).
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
    weighting: str = WEIGHTING.field()
    max_control_points: int | None = MAX_CONTROL_POINTS.field()
    initial_control_points: int | None = INITIAL_CONTROL_POINTS.field()
    knot_placement: str = KNOT_PLACEMENT.field()
    remove_knots: bool = REMOVE_KNOTS.field()
    resample_long_spans: bool = RESAMPLE_LONG_SPANS.field()
    tool_axis_length: float = TOOL_AXIS_LENGTH.field()
    closed: bool | None = CLOSED.field()
    closed_tol: float = CLOSED_TOL.field()
    start_continuity: int = START_CONTINUITY.field()
    duplicates: str = DUPLICATES.field()
    duplicate_tol: float = DUPLICATE_TOL.field()
    insertions_per_iteration: int | None = INSERTIONS_PER_ITERATION.field()
    constraints: tuple = ()        # their text form: CONSTRAINTS (nurbs_cnc.io.constraint_spec parses it)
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
        _choice(self.duplicates, "duplicates", ("reject", "drop"))
        _choice(self.weighting, "weighting", ("scale_free", "thesis"))
        _choice(self.knot_placement, "knot_placement", ("adaptive", "averaged"))
        for name in ("end_tangent", "remove_knots", "resample_long_spans"):
            value = getattr(self, name)
            if not isinstance(value, bool) and type(value).__name__ != "bool_":
                raise InputError(f"{name} = {value!r} must be True or False")
        if self.closed not in (None, True, False):
            raise InputError(f"closed = {self.closed!r} must be True, False or None (auto)")
        if self.constraints:
            # here, not at the top: the constraint module imports scipy (and any constraint
            # object means it is loaded already)
            from nurbs_cnc.core.fitting.constraints import DerivativeConstraint, PositionConstraint, TangentConstraint
        for c in self.constraints:
            if not isinstance(c, (PositionConstraint, DerivativeConstraint, TangentConstraint)):
                raise InputError(f"constraints must be PositionConstraint, DerivativeConstraint or TangentConstraint, "
                                 f"got {type(c).__name__}")

    @classmethod
    def thesis(cls, **changes) -> "FitOptions":
        """The thesis' method and settings (Sec. 3.4.1, 3.4.4, Fig. 3.9): Eq. 3.66 as printed with
        gamma = 1, beta = 1e3, alpha = 1e-8, e_max 0.02 mm, chord-error sum 0.005, 1 mrad, a C2
        start from estimated derivatives, the 5 % rule with averaged knots, one node per pass,
        no knot removal, no samples on long spans. ``changes`` override single fields."""
        settings = dict(tol_chord=0.005, beta=1.0e3, alpha=1.0e-8, weighting="thesis", knot_placement="averaged",
                        remove_knots=False, resample_long_spans=False, start_continuity=2, insertions_per_iteration=1)
        return cls(**{**settings, **changes})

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


def _choice(value, name: str, choices: tuple) -> None:
    if value not in choices:
        raise InputError(f"{name} = {value!r} must be {' or '.join(repr(c) for c in choices)}")


def _integer(value, name: str, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        accepted = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise InputError(f"{name} = {value} is outside the accepted range {accepted}")


FORMS = "point:K[:x,y,z], tangent:K:dx,dy,dz or derivative:K:R:x,y,z"
# The text form of FitOptions.constraints: the fitter node's parameter and the `fit` flag
# (nurbs_cnc.io.constraint_spec parses it).
CONSTRAINTS = Setting("constraints", str, None, f"extra equality constraints (Eq. 3.42-3.43): {FORMS} at data point "
                      "K (negative: from the end)", unset="", unset_means="none", separator=";",
                      aliases=("--constraint",))
