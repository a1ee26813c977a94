"""The segmented program: what the reader and segmenter produce and the program schedule consumes.

A segment is one continuous move the interpolator runs without a stop: a programmed line or arc
(exact NURBS), a run of short CAM blocks fitted as one double spline (Ch. 3), or a rapid. A
junction joins segment i to segment i + 1 and says whether the feed must come to rest there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry import ArcLengthTable, DoubleSpline

__all__ = ["CORNER_REASON", "JUNCTIONS", "KINDS", "MOTIONS", "Junction", "Program", "Segment", "corner_reason"]

#: "feed": cutting moves (G1/G2/G3, fitted CL points) at the programmed feed; "rapid": G0 / RAPID.
MOTIONS = ("feed", "rapid")
#: What the geometry is: an exact line, an exact arc (rational quadratic; a helix: a cubic within
#: the segmenter's helix tolerance), a fitted run, a rapid, a tool-axis turn about a standing
#: tip ("reorient": its ``table`` measures the tool-axis point, H mm up the axis, whose path is
#: the circle of radius H; a feed or a rapid move), or the curvature-continuous curve that
#: replaces a corner within a tolerance ("blend", :mod:`.blending`).
KINDS = ("line", "arc", "fitted", "rapid", "reorient", "blend")
#: "stop": the feed is zero at the junction (a corner, a motion or tool change, a program stop);
#: "tangent": tangent-continuous, the feed runs through; "blend": a corner replaced by a blend.
JUNCTIONS = ("stop", "tangent", "blend")
#: Segments must meet within this distance [mm].
CONTINUITY_TOL = 1e-6
#: How the segmenter's reason of a geometric corner starts: a 'stop' junction for no other cause
#: (no rapid, tool, feed-mode or spindle change, no program or exact stop), so it may be blended.
CORNER_REASON = "corner of "


def corner_reason(turn: float, line: int) -> str:
    """The reason of a 'stop' junction that is a corner turning ``turn`` [rad] at source ``line``."""
    return f"{CORNER_REASON}{math.degrees(turn):.3g} deg at line {line}"


def _choice(value, name: str, choices) -> str:
    if value not in choices:
        raise InputError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


@dataclass(frozen=True)
class Segment:
    """One continuous move of a program.

    Attributes
    ----------
    spline : DoubleSpline
        Tool tip (and tool-axis point) in the workpiece frame, mm.
    table : ArcLengthTable
        The tool tip's arc-length table (Sec. 3.5); ``length`` is its total, mm. For a
        'reorient' segment (the tip stands still) the table of the tool-axis point instead.
    motion : 'feed' or 'rapid'
    kind : 'line', 'arc', 'fitted', 'rapid' or 'reorient'
    feed : float or None
        Programmed feed [mm/s] (> 0); None: the run's V_max (feed moves) or the machine's rapid
        speed (rapids).
    source_lines : tuple of int
        1-based lines of the program blocks this segment came from, in order.
    tool : int or None
        Tool number in use (T word / LOADTL).
    fcp : FeedCorrectionPolynomial or None
        u(s) of Sec. 4.2.2 for this segment's table, once fitted.
    fit_report : mapping or None
        The fitter's report of a 'fitted' segment.
    """

    spline: DoubleSpline
    table: ArcLengthTable
    motion: str = "feed"
    kind: str = "fitted"
    feed: float | None = None
    source_lines: tuple[int, ...] = ()
    tool: int | None = None
    fcp: Any = None
    fit_report: Mapping | None = None

    def __post_init__(self):
        if not isinstance(self.spline, DoubleSpline):
            raise InputError(f"segment spline must be a DoubleSpline, got {type(self.spline).__name__}")
        if not isinstance(self.table, ArcLengthTable):
            raise InputError(f"segment table must be an ArcLengthTable, got {type(self.table).__name__}")
        _choice(self.motion, "segment motion", MOTIONS)
        _choice(self.kind, "segment kind", KINDS)
        if (self.kind == "rapid" and self.motion != "rapid") or \
                (self.motion == "rapid" and self.kind not in ("rapid", "reorient")):
            raise InputError(f"a {self.kind!r} segment cannot have motion {self.motion!r}")
        if self.feed is not None and not (isinstance(self.feed, (int, float)) and not isinstance(self.feed, bool)
                                          and math.isfinite(self.feed) and self.feed > 0):
            raise InputError(f"segment feed must be a finite number > 0 [mm/s] or None, got {self.feed!r}")
        object.__setattr__(self, "source_lines", tuple(int(n) for n in self.source_lines))

    @property
    def length(self) -> float:
        """Tool-tip arc length, mm (of the tool-axis point for a 'reorient' segment)."""
        return self.table.length

    @property
    def tool_axis_length(self) -> float | None:
        """H [mm]: the distance of the tool-axis spline from the tip at the start (None: 3-axis)."""
        if not self.spline.has_orientation:
            return None
        return float(np.linalg.norm(self.spline.tool_axis(self.spline.domain[0])[0]))

    def end_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool-tip position at the start and at the end of the segment, mm."""
        u0, um = self.spline.domain
        ends = self.spline.position(np.array([u0, um]))
        return ends[0], ends[1]


@dataclass(frozen=True)
class Junction:
    """Where segment i meets segment i + 1.

    kind : 'stop', 'tangent' or 'blend' (see :data:`JUNCTIONS`); turn : angle between the
    incoming and outgoing tool-tip tangents [rad]; reason : why the feed stops there (for
    messages, e.g. "corner of 90 deg at line 12", "rapid", "tool change"), or, at a 'blend'
    junction, which corner the blend replaced.
    """

    kind: str = "stop"
    turn: float = 0.0
    reason: str = ""

    def __post_init__(self):
        _choice(self.kind, "junction kind", JUNCTIONS)
        if not (isinstance(self.turn, (int, float)) and math.isfinite(self.turn) and 0.0 <= self.turn <= math.pi + 1e-12):
            raise InputError(f"junction turn must be an angle in [0, pi] rad, got {self.turn!r}")

    @property
    def is_corner(self) -> bool:
        """A 'stop' only because the path turns there (:func:`corner_reason`): nothing but the
        geometry stops the feed, so a blend may replace it."""
        return self.kind == "stop" and self.reason.startswith(CORNER_REASON)


@dataclass(frozen=True)
class Program:
    """An ordered list of segments and the junctions between them (``len(junctions) ==
    len(segments) - 1``); consecutive segments meet within :data:`CONTINUITY_TOL` mm."""

    segments: tuple[Segment, ...]
    junctions: tuple[Junction, ...] = ()
    source: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        segments, junctions = tuple(self.segments), tuple(self.junctions)
        if not segments:
            raise InputError("a program needs at least one segment")
        if len(junctions) != len(segments) - 1:
            raise InputError(f"{len(segments)} segments need {len(segments) - 1} junctions, got {len(junctions)}")
        for i, (a, b) in enumerate(zip(segments[:-1], segments[1:])):
            gap = float(np.linalg.norm(a.end_points()[1] - b.end_points()[0]))
            if gap > CONTINUITY_TOL:
                raise InputError(f"segment {i + 1} starts {gap:.6g} mm from the end of segment {i} "
                                 f"(lines {list(b.source_lines[:1])}); segments must meet")
        object.__setattr__(self, "segments", segments)
        object.__setattr__(self, "junctions", junctions)

    @classmethod
    def single(cls, spline: DoubleSpline, table: ArcLengthTable, **segment) -> "Program":
        """The one-segment program of a single fitted toolpath (a version-1 document)."""
        return cls((Segment(spline, table, **segment),))

    @property
    def length(self) -> float:
        """Total path length over all segments, rapids included, mm (see Segment.length)."""
        return float(sum(s.length for s in self.segments))

    def __len__(self) -> int:
        return len(self.segments)
