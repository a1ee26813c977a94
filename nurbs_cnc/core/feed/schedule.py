"""Feed scheduling of a fitted toolpath on a machine: geometry + kinematics -> constraint curve -> plan.

    result = schedule_toolpath(document, load_machine("five_axis_trt"), FeedLimits(250, 1000, 1e4))

The s-grid is uniform in the tool tip's arc length. At each grid point u(s) comes from the
arc-length table (Sec. 3.5), the tool-tip derivatives C', C'', C''' and the orientation
derivatives from the double spline (Eq. 4.50-4.51), the axis derivatives in u from the inverse
kinematics (Eq. 4.46-4.54) and in s by the chain rule (Eq. 4.44-4.45), and the curvature from
Eq. 4.68. ``toolpath`` may be a ToolpathDocument (its stored arc-length table is used) or a
DoubleSpline.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed.constraints import (
    AxisLimits, ConstraintCurve, FeedLimits, PointLimits, check_tangential_limits, curve_from_points, point_limits,
)
from nurbs_cnc.core.feed.planner import FeedScheduler, ScheduleResult
from nurbs_cnc.core.geometry import ArcLengthTable, DoubleSpline, arc_length, arc_length_inverse
from nurbs_cnc.core.kinematics import kinematics_for, to_arc_length

DEFAULT_STEP = 0.1           # s-grid spacing [mm]
MIN_POINTS = 1001
MAX_POINTS = 400_001
REFINE_RATIO = 1.02          # a cell whose limits differ by more than this is halved ...
MIN_STEP = 1e-4              # ... down to this length [mm]
REFINE_PASSES = 12


def _spline_and_table(toolpath, arc_eps: float) -> tuple[DoubleSpline, ArcLengthTable]:
    if isinstance(toolpath, DoubleSpline):
        spline, table = toolpath, None
    elif hasattr(toolpath, "spline") and hasattr(toolpath, "arc_length"):
        spline, table = toolpath.spline(), toolpath.arc_length
    else:
        raise InputError(f"toolpath must be a ToolpathDocument or a DoubleSpline, got {type(toolpath).__name__}")
    if table is None:
        table = arc_length(spline.tool_tip, arc_eps)
    return spline, table


def _grid(S: float, step: float | None, points: int | None) -> np.ndarray:
    if points is None:
        step = DEFAULT_STEP if step is None else step
        if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step <= 0:
            raise InputError(f"grid step must be finite and > 0 mm, got {step!r}")
        points = int(math.ceil(S / step)) + 1
        points = min(max(points, MIN_POINTS), MAX_POINTS)
    elif isinstance(points, bool) or not isinstance(points, int) or not 2 <= points <= MAX_POINTS:
        raise InputError(f"grid points must be an integer in [2, {MAX_POINTS}], got {points!r}")
    s = np.linspace(0.0, S, points)
    s[-1] = S
    return s


def _merge(s: np.ndarray, extra: np.ndarray, S: float, gap: float) -> np.ndarray:
    """Sorted union of grid points, dropping points within ``gap`` of a kept one."""
    s = np.unique(np.clip(np.concatenate([s, extra]), 0.0, S))
    keep = np.concatenate([[True], np.diff(s) > gap])
    s = s[keep]
    s[0], s[-1] = 0.0, S
    return s


class _AxisDerivatives:
    """Q_s, Q_ss, Q_sss and the curvature at displacements s of a toolpath on a machine."""

    def __init__(self, spline: DoubleSpline, inverse, machine, branch: str):
        self.spline, self.inverse, self.branch = spline, inverse, branch
        self.kin = kinematics_for(machine)

    def __call__(self, s: np.ndarray):
        u = self.inverse(s)
        C = self.spline.tool_tip.derivatives(u, 3)
        if C.shape[2] == 2:
            C = np.concatenate([C, np.zeros(C.shape[:2] + (1,))], axis=2)
        if self.spline.has_orientation:
            O = self.spline.orientation(u, 3)
        elif self.kin.n_axes > 2:
            O = np.zeros_like(C)
            O[0, :, 2] = 1.0                 # a 3-axis toolpath keeps the tool vertical
        else:
            O = None
        ik = self.kin.inverse_derivatives(C, O, branch=self.branch)
        _, Q_s, Q_ss, Q_sss = to_arc_length(ik.derivatives, C)
        return Q_s, Q_ss, Q_sss, self.spline.tool_tip.curvature(u)


def toolpath_constraint_curve(toolpath, machine, limits: FeedLimits, *, step: float | None = None,
                              points: int | None = None, branch: str = "auto", arc_eps: float = 1e-10,
                              refine_ratio: float = REFINE_RATIO, min_step: float = MIN_STEP) -> ConstraintCurve:
    """The constraint curve of ``toolpath`` on ``machine`` (a core.machine.Machine).

    The grid is uniform (``step`` [mm], default 0.1, or ``points``) joined with the arc-length
    table's nodes and the knots' displacements (both dense where the curve changes fast, e.g.
    at clustered knots), then refined: a cell across which some limit changes by more than
    ``refine_ratio`` is halved, down to ``min_step`` [mm], so narrow features such as a curvature
    spike between two points are resolved. Only new points are evaluated. branch: the A/C branch
    rule of the kinematics. arc_eps: arc-length tolerance if the toolpath carries no table.
    Raises LimitError if the path leaves a stroke or A_max / J_max exceed a linear axis' limit.
    """
    check_tangential_limits(AxisLimits.from_machine(machine), limits)
    spline, table = _spline_and_table(toolpath, arc_eps)
    inverse = functools.partial(arc_length_inverse, spline.tool_tip, table)
    table_s = np.asarray(table.s, dtype=float)
    S = float(table_s[-1])
    axes = AxisLimits.from_machine(machine)
    derivatives = _AxisDerivatives(spline, inverse, machine, branch)
    gap = min_step / 4.0
    s = _merge(_grid(S, step, points), np.concatenate([table_s, np.asarray(table.span_s, dtype=float)]), S, gap)
    values = point_limits(*derivatives(s), axes, limits)
    for _ in range(REFINE_PASSES):
        rows = np.vstack([values.cruise, values.ladder])
        lo = np.minimum(rows[:, :-1], rows[:, 1:])
        hi = np.maximum(rows[:, :-1], rows[:, 1:])
        # Per limit: a large change across the cell (zero on both sides is no change).
        split = np.any((hi > refine_ratio * lo) & (hi > 0.0), axis=0) & (np.diff(s) > 2.0 * min_step)
        if not split.any() or s.size + split.sum() > MAX_POINTS:
            break
        new = 0.5 * (s[:-1] + s[1:])[split]
        order = np.argsort(np.concatenate([s, new]), kind="stable")
        s = np.concatenate([s, new])[order]
        values = PointLimits.concatenate([values, point_limits(*derivatives(new), axes, limits)]).take(order)
    return curve_from_points(s, values, axes, limits)


def schedule_toolpath(toolpath, machine, limits: FeedLimits, *, profile: str = "limited-jerk",
                      level_ratio=None, step: float | None = None, points: int | None = None,
                      branch: str = "auto", arc_eps: float = 1e-10) -> ScheduleResult:
    """Constraint curve and feed plan of a toolpath in one call; ``compute_time`` covers both."""
    started = time.perf_counter()
    scheduler = FeedScheduler(profile=profile, level_ratio=level_ratio)
    curve = toolpath_constraint_curve(toolpath, machine, limits, step=step, points=points, branch=branch,
                                      arc_eps=arc_eps)
    result = scheduler.plan(curve)
    return dataclasses.replace(result, compute_time=time.perf_counter() - started)
