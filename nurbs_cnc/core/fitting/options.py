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
        if self.duplicates not in ("reject", "drop"):
            raise InputError(f"duplicates = {self.duplicates!r} must be 'reject' or 'drop'")
        if not isinstance(self.end_tangent, bool) and type(self.end_tangent).__name__ != "bool_":
            raise InputError(f"end_tangent = {self.end_tangent!r} must be True or False")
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


FORMS = "point:K[:x,y,z], tangent:K:dx,dy,dz or derivative:K:R:x,y,z"
# The text form of FitOptions.constraints: the fitter node's parameter and the `fit` flag
# (nurbs_cnc.io.constraint_spec parses it).
CONSTRAINTS = Setting("constraints", str, None, f"extra equality constraints (Eq. 3.42-3.43): {FORMS} at data point "
                      "K (negative: from the end)", unset="", unset_means="none", separator=";",
                      aliases=("--constraint",))
