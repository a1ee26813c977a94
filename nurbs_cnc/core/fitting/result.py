"""What a fit returns: a status, the two splines, the errors per point and a JSON-ready report."""
from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field

import numpy as np

from nurbs_cnc.core.errors import ConvergenceError
from nurbs_cnc.core.geometry import NurbsCurve

__all__ = ["FitStatus", "IterationRecord", "SeamReport", "FitReport", "FitResult"]


class FitStatus(enum.Enum):
    CONVERGED = "converged"                     # every tolerance holds, at the points and between them
    MAX_CONTROL_POINTS = "max_control_points"   # the cap was reached first; the best fit is returned
    STALLED = "stalled"                         # no node could be inserted where a tolerance fails
    CANCELLED = "cancelled"                     # the progress callback asked to stop
    OUT_OF_BOUNDS = "out_of_bounds"             # the best fit leaves the data's bounding box: never run it


@dataclass(frozen=True)
class IterationRecord:
    """One pass of the tolerance loop (Fig. 3.9): a fit, its parameter correction and its errors.

    Lengths in mm, angles in rad; the chord-error sum is Eq. 3.55 (mm times parameter units on [0, 1]),
    None on passes where no chord tolerance was checked.
    ``inserted`` are the node parameters added after this pass (empty for the last one); ``removed``
    the knots this pass was fitted without (the removal phase); ``max_deviation`` the largest
    distance between the curve and the polyline, either way, where it was measured (None before
    the points held their tolerances).
    """

    iteration: int
    control_points: int
    max_error: float
    mean_error: float
    chord_error_sum: float | None
    max_orientation_error: float | None
    inserted: tuple[float, ...] = ()
    reason: str = ""
    removed: tuple[float, ...] = ()
    max_deviation: float | None = None


@dataclass(frozen=True)
class SeamReport:
    """Continuity across the seam of a closed path: the jumps of C, C', C'' between u_m and u_0.

    ``order`` is the highest derivative order imposed equal (the end conditions), ``jumps`` the
    measured |C^(r)(u_m) - C^(r)(u_0)|, r = 0..2, and the same for the orientation's tool axis.
    """

    order: int
    jumps: tuple[float, float, float]
    tool_axis_jumps: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class FitReport:
    """Summary of a fit, as it goes into the toolpath document's ``fit_report`` section.

    ``max_deviation`` / ``max_polyline_deviation``: the largest distance of the curve from the CL
    polyline between the points and of the polyline from the curve, mm; ``max_axis_deviation``
    the tool axis' likewise, rad; ``max_allowance`` the largest chord allowance h_k the safety
    rule granted (mm, :mod:`.polyline`); ``where`` the worst place of a fit that missed.
    """

    status: str
    message: str
    degree: int
    points: int
    control_points: int
    initial_control_points: int
    iterations: int
    max_error: float
    mean_error: float
    chord_error_sum: float
    max_orientation_error: float | None
    length: float
    closed: bool
    tolerances: dict
    weights: dict
    tool_axis_length: float | None
    elapsed_s: float
    history: tuple[IterationRecord, ...] = ()
    seam: SeamReport | None = None
    dropped_points: tuple[int, ...] = ()
    source: str = ""
    max_deviation: float | None = None
    max_polyline_deviation: float | None = None
    max_axis_deviation: float | None = None
    max_allowance: float | None = None
    weighting: str = "scale_free"
    where: dict | None = None
    extra: dict = field(default_factory=dict)

    def to_dict(self, history: bool = True) -> dict:
        out = asdict(self)
        out["history"] = [asdict(h) for h in self.history] if history else []
        for h in out["history"]:
            h["inserted"] = list(h["inserted"])
            h["removed"] = list(h["removed"])
        out["dropped_points"] = list(self.dropped_points)
        if self.seam is not None:
            out["seam"] = {"order": self.seam.order, "jumps": list(self.seam.jumps),
                           "tool_axis_jumps": None if self.seam.tool_axis_jumps is None
                           else list(self.seam.tool_axis_jumps)}
        return out


@dataclass(frozen=True)
class FitResult:
    """The outcome of :func:`~nurbs_cnc.core.fitting.fit_toolpath`.

    Attributes
    ----------
    status : FitStatus
    tool_tip : NurbsCurve
        C(u), 3-D (mm), degree p, on [0, 1].
    tool_axis_top : NurbsCurve or None
        C^up(u) on the same knots; None for 3-axis data (no orientation).
    parameters : ndarray (M + 1,)
        u_bar_k, the foot points of the data on C.
    point_errors : ndarray (M + 1,)
        e_k (Eq. 3.53), mm.
    chord_errors : ndarray (N - 1,)
        Q_ek (Eq. 3.56) per span of the polyline (the chords, cut where long spans got samples).
    orientation_errors : ndarray (M + 1,) or None
        e_theta_k (Eq. 3.54), rad.
    report : FitReport
    deviation : Deviation or None
        The safety check's measurements between the points (:mod:`.deviation`).
    polyline : Polyline or None
        The polyline the fit ran on and was checked against (data rows and interior samples).
    row_parameters : ndarray (N,) or None
        The foot parameters of every polyline row.
    """

    status: FitStatus
    tool_tip: NurbsCurve
    tool_axis_top: NurbsCurve | None
    parameters: np.ndarray
    point_errors: np.ndarray
    chord_errors: np.ndarray
    orientation_errors: np.ndarray | None
    report: FitReport
    deviation: object = None
    polyline: object = None
    row_parameters: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status is FitStatus.CONVERGED

    @property
    def spline(self):
        """The fit as a geometry DoubleSpline (tool tip and tool-axis top on shared knots)."""
        from nurbs_cnc.core.geometry.double_spline import DoubleSpline

        return DoubleSpline(self.tool_tip, self.tool_axis_top)

    def raise_for_status(self) -> "FitResult":
        """Return self if converged, else raise ConvergenceError carrying this result as ``best``."""
        if not self.ok:
            raise ConvergenceError(self.report.message, best=self)
        return self
