"""Interpolation of a whole part program: one displacement s(k) over every segment (Sec. 4.2).

    interpolator = ProgramInterpolator.from_schedule(program, schedule)   # core Program + its schedule
    result = interpolator.interpolate(s)          # s(k) on the program's global displacement, mm
    result.segment, result.source_line, result.u, result.position, result.orientation

The program schedule (:func:`~nurbs_cnc.core.feed.program_schedule.schedule_program`) plans one
profile over the global s; segment i covers [breaks[i], breaks[i + 1]] of it. A sample at global s
lies in the segment that holds it (a junction belongs to the segment it starts), at the local
displacement s - breaks[i], and that segment's own feed correction polynomial gives u
(Eq. 4.20-4.21; the exact arc-length inverse for a segment without one). Exact lines and arcs are
evaluated as the rational NURBS they are; a reorientation's table measures the tool-axis point, so
its tip stands while the axis turns.

Stops: the feed rests at every stop junction (a sharp corner, a rapid, a tool change) for an
instant t_b, and the sample nearest it (|t_k - t_b| <= Ts / 2) lies within J_max Ts^3 / 48 of the
corner, not on it. Samples within :data:`STOP_SNAP` of a stop's displacement are placed on it
exactly, so the reference visits every programmed corner; s stays non-decreasing (the samples
around a stop bracket it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry.arclength_inverse import arc_length_inverse
from nurbs_cnc.core.program import Program

__all__ = ["STOP_SNAP", "ProgramInterpolationResult", "ProgramInterpolator"]

#: A sample this close to a stop junction's displacement [mm] is put on it (module docstring). It
#: holds the nearest sample for J_max Ts^3 / 48 <= 1e-6 mm (J_max up to 4.8e4 mm/s^3 at Ts = 1 ms)
#: and moves a sample by no more, so the reference's jerk changes by at most 3 STOP_SNAP / Ts^3
#: (3e3 mm/s^3) in one sample; far below every fit tolerance and encoder step.
STOP_SNAP = 1e-6
_VERTICAL = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ProgramInterpolationResult:
    """The reference of every sample of a program run.

    s : (K,) global displacement [mm], snapped onto the stops; segment : (K,) int index of the
    segment each sample lies in; local_s : (K,) displacement inside it [mm]; u : (K,) its curve
    parameter; position : (K, 3) tool tip [mm] (z = 0 for a planar segment); orientation : (K, 3)
    unit tool axis (+z where a segment has none); source_line : (K,) first source line of the
    segment (0: none); status : 'ok', or 'incomplete' when s stops before the program's end.
    """

    s: np.ndarray
    segment: np.ndarray
    local_s: np.ndarray
    u: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    source_line: np.ndarray
    status: str


class ProgramInterpolator:
    """Global displacement -> (segment, u, tool pose) over a segmented program.

    Parameters
    ----------
    program : core.program.Program
        Its segments' ``fcp`` (FeedCorrectionPolynomial of their table) are used where present.
    breaks : array_like, shape (n_segments + 1,)
        Global s [mm] where each segment starts (and the last ends), non-decreasing from 0
        (``ProgramScheduleResult.breaks``).
    stops : array_like of bool, shape (n_segments - 1,), optional
        Whether the feed rests at each junction (scheduled kind 'stop'); default: the program's
        own junction kinds.
    """

    def __init__(self, program: Program, breaks, stops=None):
        if not isinstance(program, Program):
            raise InputError(f"ProgramInterpolator takes a core.program.Program, got {type(program).__name__}")
        breaks = np.asarray(breaks, dtype=float)
        n = len(program.segments)
        if breaks.shape != (n + 1,) or not np.all(np.isfinite(breaks)) or breaks[0] != 0.0 \
                or np.any(np.diff(breaks) < 0.0):
            raise InputError(f"breaks must be {n + 1} non-decreasing displacements from 0 mm, got shape "
                             f"{breaks.shape}")
        if stops is None:
            stops = [j.kind == "stop" for j in program.junctions]
        stops = np.asarray(stops, dtype=bool)
        if stops.shape != (n - 1,):
            raise InputError(f"stops must have one flag per junction ({n - 1}), got shape {stops.shape}")
        self.program = program
        self.breaks = breaks
        self.length = float(breaks[-1])
        self.stop_s = np.unique(np.concatenate([[0.0], breaks[1:-1][stops], [self.length]]))
        self.first_lines = np.array([seg.source_lines[0] if seg.source_lines else 0 for seg in program.segments])

    @classmethod
    def from_schedule(cls, program: Program, schedule) -> "ProgramInterpolator":
        """From a ``ProgramScheduleResult`` of ``program``: its breaks and scheduled stops."""
        return cls(program, schedule.breaks, [j.kind == "stop" for j in schedule.junctions])

    def segment_at(self, s) -> np.ndarray:
        """Index of the segment holding each global s [mm] (a junction: the segment it starts)."""
        index = np.searchsorted(self.breaks, np.asarray(s, dtype=float), side="right") - 1
        return np.clip(index, 0, len(self.program.segments) - 1)

    def snap(self, s) -> np.ndarray:
        """s [mm] with every sample within STOP_SNAP of a stop put on it (module docstring)."""
        s = np.array(s, dtype=float)
        nearest = np.clip(np.searchsorted(self.stop_s, s), 1, self.stop_s.size - 1)
        below, above = self.stop_s[nearest - 1], self.stop_s[nearest]
        stop = np.where(s - below <= above - s, below, above)
        return np.where(np.abs(s - stop) <= STOP_SNAP, stop, s)

    def _check(self, s) -> np.ndarray:
        try:
            s = np.array(s, dtype=float).reshape(-1)
        except (TypeError, ValueError) as error:
            raise InputError(f"s must be a sequence of displacements in mm: {error}") from None
        if not np.all(np.isfinite(s)):
            raise InputError(f"s[{int(np.argmin(np.isfinite(s)))}] is not finite")
        slack = 1e-9 * max(1.0, self.length)
        if s.size and (s.min() < -slack or s.max() > self.length + slack):
            raise DomainError(f"s must lie in the program's [0, {self.length!r}] mm, got "
                              f"[{float(s.min())!r}, {float(s.max())!r}]")
        return np.clip(s, 0.0, self.length)

    def interpolate(self, s) -> ProgramInterpolationResult:
        """The reference of displacements s [mm]; vectorized per segment present in s."""
        s = self.snap(self._check(s))
        index = self.segment_at(s)
        local = np.empty_like(s)
        u = np.empty_like(s)
        position = np.zeros((s.size, 3))
        orientation = np.tile(_VERTICAL, (s.size, 1))
        order = np.argsort(index, kind="stable")
        present, starts = np.unique(index[order], return_index=True)
        for i, rows in zip(present.tolist(), np.split(order, starts[1:])):
            local[rows], u[rows], tip, axis = self._segment(i, s[rows])
            position[rows, :tip.shape[1]] = tip
            if axis is not None:
                orientation[rows] = axis
        status = "ok" if s.size and s[-1] >= self.length else "incomplete"
        return ProgramInterpolationResult(s, index, local, u, position, orientation, self.first_lines[index], status)

    def _segment(self, i: int, s: np.ndarray):
        """(local s, u, tip (n, d), unit axis (n, 3) or None) of segment i at global s."""
        segment = self.program.segments[i]
        local = np.clip(s - self.breaks[i], 0.0, segment.length)
        if segment.fcp is not None:
            u = np.asarray(segment.fcp(local), dtype=float).reshape(-1)
        else:
            path = segment.spline.tool_axis_top if segment.kind == "reorient" else segment.spline.tool_tip
            u = arc_length_inverse(path, segment.table, local)
        tip = segment.spline.position(u)
        axis = segment.spline.orientation(u, 0)[0] if segment.spline.has_orientation else None
        return local, u, tip, axis

    def __repr__(self) -> str:
        return f"ProgramInterpolator({len(self.program.segments)} segments, {self.length:.6g} mm)"
