"""Blocks -> :class:`~nurbs_cnc.core.program.Program`: where the feed must stop, what is exact, what is fitted.

    result = segment_program(blocks, SegmentOptions(), FitOptions())
    result.program.segments, result.program.junctions, result.warnings, result.status

1. Hard breaks. The feed stops between two blocks where the motion changes between rapid and
   feed, the tool, the feed mode or the spindle changes, or the program stops (M0, G4, G61 ...).
2. Exact geometry. Rapids, arcs and lines that are not part of a fitted run become exact NURBS
   (:mod:`.curves`): a line is a line, an arc the rational quadratic of its circle, a helix a
   cubic within ``helix_tolerance``; a tool-axis turn about a standing tip is its own segment.
3. Fitted runs. A run of linear feed blocks is a CAM-discretized smooth curve when every
   vertex inside it is smooth: it turns by at most ``corner_angle``, and rounding it would move
   the path at most ``corner_tolerance``, estimated as (l / 2) tan(theta / 4) with l the shorter
   of the two blocks (the deviation of a circle tangent to both at their midpoints). Vertices
   where either fails are corners, and a polyline of long blocks stays exact lines. A run whose
   points all lie on one line (and keep one tool axis) is that one exact line; any other run of
   at least ``min_fit_points`` points is fitted with the double-spline fitter (Ch. 3); blocks
   much longer than the run's median get interior points so the fit keeps them straight. Every
   fit is checked against the polyline between its points (:func:`.deviation.polyline_deviation`).
   A run the fitter cannot fit with the given settings is tried once more with the start free
   (start_continuity 0) and no jerk weight (alpha 0), the settings that converge on CAM runs
   where the thesis' defaults stall (issue 13), then as two halves (the feed stops between them);
   what still misses a tolerance, or strays, is replaced by its exact lines with a warning, so
   no segment leaves the programmed path.
4. Junctions. Between two segments the feed runs through ('tangent') only when no hard break
   separates them, the tool tip turns by at most ``tangent_angle`` and the tool axis' rate along
   the path jumps by at most tan(tangent_angle) (both parts of the pose tangent continuous);
   everywhere else it is a 'stop', with the reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Sequence

import numpy as np

from nurbs_cnc.core.errors import ConvergenceError, InputError
from nurbs_cnc.core.fitting import FitOptions, fit_toolpath
from nurbs_cnc.core.program.blocks import Block, BlockProgram
from nurbs_cnc.core.program.curves import arc_spline, helix_spline, line_spline, segment_table
from nurbs_cnc.core.program.deviation import polyline_deviation
from nurbs_cnc.core.program.segments import KINDS, Junction, Program, Segment, corner_reason

__all__ = ["SegmentOptions", "SegmentResult", "SegmentStatus", "segment_program"]

DEFAULT_ARC_EPS = 1e-12
# Points of a fitted run beyond which it is fitted in pieces (the fitter's cost grows with the run).
MAX_RUN_POINTS = 2000
# A run of at most this many points may use a control point per point (fit_cap_ratio applies above).
SMALL_RUN = 24


def _setting(default, unit: str, help: str, range_):
    return field(default=default, metadata={"unit": unit, "range": range_, "help": help})


@dataclass(frozen=True)
class SegmentOptions:
    """Settings of :func:`segment_program`.

    Attributes
    ----------
    corner_angle : float
        Largest turn [deg] at a vertex inside a fitted run, in (0, 180). Default 30: a turn a
        machinist sees as a corner; CAM discretizing a fillet of radius R at chord tolerance e
        turns by sqrt(8 e / R) per point, 16 deg for a 0.5 mm fillet at 0.01 mm, so fillets
        stay smooth and pocket corners (90 deg) stop.
    corner_tolerance : float
        Largest rounding [mm] of a vertex a fit may make, (l / 2) tan(theta / 4), in (0, 10].
        Default 0.05 mm: above the chord tolerance of CAM finishing and semi-finishing (0.001 -
        0.02 mm), far below a real polyline's vertices (a 10 mm edge turning 10 deg: 0.22 mm).
    tangent_angle : float
        Largest turn [deg] between two segments the feed runs through without stopping, in
        [0, 10]. Default 0.1: the velocity direction then jumps by v theta, at 250 mm/s 0.44 mm/s
        in one 1 ms sample (436 mm/s^2, a fifth of the axes' 2000 mm/s^2).
    min_fit_points : int
        Fewest points of a run fitted as one curve, >= 5 (shorter smooth runs stay exact lines).
        Default 6.
    axis_jump_angle : float
        Largest tool-axis turn [deg] within one block of a fitted run, in (0, 180). Default 10:
        CAM 5-axis output turns the axis a few degrees per point; a larger turn is a
        reorientation, run on its own with stops.
    feed_tolerance : float
        Largest relative change of the programmed feed within one fitted run, in [0, 10].
        Default 0.05; the run's segment takes the lowest feed of its blocks.
    helix_tolerance : float
        How close [mm] the cubic of a helical arc stays to the helix, in [1e-9, 0.01]. Default
        1e-4 mm, 200 times below the fit's default position tolerance.
    fit_cap_ratio : float
        A fitted run may use at most this fraction of its points as control points (and never
        more than the fit options' own cap), in (0, 1]. Default 0.5: a curve that needs more is
        no more compact than the run's exact lines, and a fit climbing to one control point per
        point costs a pass per node.
    resample_factor : float
        A block of a fitted run longer than this many times the run's median block gets interior
        points, in [1.5, 1000]. Default 4.
    line_factor : float
        A block longer than this many times its run's median block is no part of a curve: it cuts
        the run and stays an exact line, in [2, 1e6]. Default 10: a flat stretch between two
        curved ones of a CAM finishing pass (a cubic cannot turn from a tight curve into a long
        straight span within the tolerance without many knots, and the thesis' tolerance loop
        stalls there).
    reorient_length : float
        A block whose tool tip moves at most this much [mm] while its tool axis turns is a
        reorientation (kind 'reorient': scheduled along the tool-axis point), in [0, 0.1].
        Default 1e-3 mm: below the resolution of a program's 3- or 4-decimal words, so a rotary
        move about a point that a post rounded stays one.
    arc_eps : float
        Tolerance of the arc-length tables (Eq. 3.59), in [1e-15, 1e-3]. Default 1e-12.
    """

    corner_angle: float = _setting(30.0, "deg", "largest turn inside a fitted run", (1e-6, 179.0))
    corner_tolerance: float = _setting(0.05, "mm", "largest rounding of a vertex a fit may make", (1e-6, 10.0))
    tangent_angle: float = _setting(0.1, "deg", "largest turn the feed runs through", (0.0, 10.0))
    min_fit_points: int = _setting(6, "", "fewest points of a fitted run", (5, 100000))
    axis_jump_angle: float = _setting(10.0, "deg", "largest tool-axis turn per block in a fitted run", (1e-6, 179.0))
    feed_tolerance: float = _setting(0.05, "", "largest relative feed change in a fitted run", (0.0, 10.0))
    helix_tolerance: float = _setting(1e-4, "mm", "how close a helix's cubic stays to the helix", (1e-9, 0.01))
    fit_cap_ratio: float = _setting(0.6, "", "largest control points per point of a fitted run", (1e-3, 1.0))
    resample_factor: float = _setting(4.0, "", "a block this many times the median gets interior points",
                                      (1.5, 1000.0))
    line_factor: float = _setting(10.0, "", "a block this many times the median stays an exact line", (2.0, 1e6))
    reorient_length: float = _setting(1e-3, "mm", "largest tip motion of a reorientation", (0.0, 0.1))
    arc_eps: float = _setting(DEFAULT_ARC_EPS, "mm", "arc-length table tolerance (Eq. 3.59)", (1e-15, 1e-3))

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            low, high = f.metadata["range"]
            integer = f.type in ("int", int)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
                raise InputError(f"{f.name} must be {'an integer' if integer else 'a number'}, got {value!r}")
            if not (math.isfinite(value) and low <= value <= high):
                raise InputError(f"{f.name} = {value!r} is outside [{low:g}, {high:g}] {f.metadata['unit']}".rstrip())

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


class SegmentStatus:
    OK = "ok"                  # every run fitted within its tolerances, or exact
    FALLBACK = "fallback"      # some fitted runs were replaced by their exact lines (see warnings)


@dataclass(frozen=True)
class SegmentResult:
    """The program, what the segmenter noticed, and counts of what it made."""

    program: Program
    status: str
    warnings: tuple[str, ...]
    counts: dict

    @property
    def ok(self) -> bool:
        return self.status == SegmentStatus.OK


# -- vertex and run classification --------------------------------------------------------------
def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(2.0 * math.atan2(np.linalg.norm(a - b), np.linalg.norm(a + b)))


def _hard_break(a: Block, b: Block) -> str:
    """Why the feed must stop between blocks a and b ('' when nothing forces it)."""
    if (a.motion == "rapid") != (b.motion == "rapid"):
        return f"rapid (line {b.line})" if b.motion == "rapid" else f"feed after a rapid (line {b.line})"
    if a.tool != b.tool:
        return f"tool change (line {b.line})"
    if a.feed_mode != b.feed_mode:
        return f"feed mode change to {b.feed_mode} (line {b.line})"
    if a.spindle != b.spindle:
        return f"spindle change (line {b.line})"
    return b.stop_before


class _Classifier:
    def __init__(self, options: SegmentOptions):
        self.o = options
        self.corner = math.radians(options.corner_angle)
        self.axis_jump = math.radians(options.axis_jump_angle)
        self.tangent = math.radians(options.tangent_angle)

    def fittable(self, b: Block) -> bool:
        return b.motion == "linear" and b.length > self.o.reorient_length and b.axis_turn <= self.axis_jump

    def smooth(self, a: Block, b: Block) -> bool:
        """Can a fit run through the vertex between linear blocks a and b?"""
        theta = _angle(a.tangents()[1], b.tangents()[0])
        rounding = 0.5 * min(a.length, b.length) * math.tan(theta / 4.0)
        return theta <= self.corner and rounding <= self.o.corner_tolerance

    def same_feed(self, first: Block, b: Block) -> bool:
        if first.feed is None or b.feed is None:
            return first.feed is None and b.feed is None
        return abs(b.feed - first.feed) <= self.o.feed_tolerance * first.feed

    def runs(self, blocks: Sequence[Block]) -> list[list[Block]]:
        """Blocks grouped into maximal candidate runs (single blocks where nothing joins)."""
        out: list[list[Block]] = []
        for b in blocks:
            run = out[-1] if out else None
            if (run is not None and self.fittable(b) and self.fittable(run[-1]) and not _hard_break(run[-1], b)
                    and self.same_feed(run[0], b) and self.smooth(run[-1], b)):
                run.append(b)
            else:
                out.append([b])
        return out

    @staticmethod
    def collinear(run: list[Block]) -> bool:
        """True when every point of the run lies on the chord from its start to its end (to
        rounding) and the tool axis does not change: the run is one line."""
        if len(run) < 2 or any(b.has_axis and b.axis_turn > 0.0 for b in run):
            return False
        if run[0].has_axis and any(_angle(run[0].axis_start, b.axis_end) > 1e-12 for b in run):
            return False
        a, b = run[0].start, run[-1].end
        chord = b - a
        length = float(np.linalg.norm(chord))
        if length <= 0.0:
            return False
        points = np.array([blk.end for blk in run[:-1]]) - a
        along = points @ chord / length
        off = np.linalg.norm(points - np.outer(along, chord / length), axis=1)
        return bool(np.all(off <= 1e-9 * max(1.0, length)) and np.all(np.diff(np.concatenate([[0.0], along,
                                                                                                [length]])) > 0.0))


# -- segments -----------------------------------------------------------------------------------
def _exact(block: Block, options: SegmentOptions, H: float) -> Segment:
    """The exact segment of one block."""
    if block.has_axis and block.length <= options.reorient_length and not block.is_arc:
        spline = line_spline(block.start, block.end, block.axis_start, block.axis_end, tool_axis_length=H)
        kind = "reorient"
    elif block.is_arc:
        if abs(block.rise) <= 1e-9:
            spline = arc_spline(block.centre, block.normal, block.start, block.end, block.sweep, block.axis_start,
                                block.axis_end, tool_axis_length=H)
        else:
            spline, _ = helix_spline(block.centre, block.normal, block.start, block.end, block.sweep,
                                     block.axis_start, block.axis_end, tool_axis_length=H,
                                     tolerance=options.helix_tolerance)
        kind = "arc"
    else:
        spline = line_spline(block.start, block.end, block.axis_start, block.axis_end, tool_axis_length=H)
        kind = "rapid" if block.motion == "rapid" else "line"
    rapid = block.motion == "rapid"
    table = segment_table(spline, options.arc_eps, on_axis=kind == "reorient")
    return Segment(spline, table, motion="rapid" if rapid else "feed", kind=kind,
                   feed=None if rapid else block.feed, source_lines=(block.line,), tool=block.tool)


def _merged_line(run: list[Block], options: SegmentOptions, H: float) -> Segment:
    """One exact line for a run of collinear blocks."""
    first, last = run[0], run[-1]
    spline = line_spline(first.start, last.end, first.axis_start, last.axis_end, tool_axis_length=H)
    feeds = [b.feed for b in run if b.feed is not None]
    return Segment(spline, segment_table(spline, options.arc_eps), motion="feed", kind="line",
                   feed=min(feeds) if feeds else None, source_lines=tuple(b.line for b in run), tool=first.tool)


def _slerp(a: np.ndarray, b: np.ndarray, f: np.ndarray) -> np.ndarray:
    theta = _angle(a, b)
    if theta <= 1e-12:
        return np.repeat(a[None, :], f.size, axis=0)
    return (np.sin((1.0 - f[:, None]) * theta) * a + np.sin(f[:, None] * theta) * b) / math.sin(theta)


def _run_points(run: list[Block], factor: float):
    """Points, axes and source lines of a run, long blocks given interior points."""
    lengths = np.array([b.length for b in run])
    median = float(np.median(lengths))
    points, axes, lines = [run[0].start], [run[0].axis_start], [run[0].line]
    for b, length in zip(run, lengths):
        extra = min(int(math.ceil(length / median)) - 1, 50) if length > factor * median else 0
        if extra > 0:
            f = np.arange(1, extra + 1) / (extra + 1)
            points.extend(b.start + f[:, None] * (b.end - b.start))
            axes.extend(_slerp(b.axis_start, b.axis_end, f) if b.has_axis else [None] * extra)
            lines.extend([b.line] * extra)
        points.append(b.end)
        axes.append(b.axis_end)
        lines.append(b.line)
    O = np.array(axes) if run[0].has_axis else None
    return np.array(points), O, lines


class _Fitter:
    def __init__(self, options: SegmentOptions, fit: FitOptions, source: str, classifier: _Classifier):
        self.o, self.fit, self.source, self.c = options, fit, source, classifier
        self.warnings: list[str] = []
        self.fallbacks = 0

    def where(self, run: list[Block]) -> str:
        first, last = run[0].line, run[-1].line
        return f"{self.source}:{first}-{last}" if self.source else f"lines {first}-{last}"

    def segment(self, run: list[Block], halves: int = 1) -> list[tuple[Segment, Block, Block]]:
        """One fitted segment of the run, or, if that fit cannot be trusted, its two halves fitted
        on their own (``halves`` times deep), and the exact lines of what still fails:
        (segment, first block, last block) each."""
        try:
            return [(self._fitted(run), run[0], run[-1])]
        except (InputError, ConvergenceError) as error:
            middle = len(run) // 2
            if halves > 0 and min(middle, len(run) - middle) + 1 >= self.o.min_fit_points:
                return self.segment(run[:middle], halves - 1) + self.segment(run[middle:], halves - 1)
            self.fallbacks += 1
            self.warnings.append(f"{self.where(run)}: the {len(run)} blocks run as exact lines with stops, not as one "
                                 f"fitted curve: {error}")
            return [(_exact(b, self.o, self.fit.tool_axis_length), b, b) for b in run]

    def _fitted(self, run: list[Block]) -> Segment:
        P, O, lines = _run_points(run, self.o.resample_factor)
        closed = bool(np.linalg.norm(P[-1] - P[0]) <= 1e-9 and self.c.smooth(run[-1], run[0]))
        cap = max(min(P.shape[0], SMALL_RUN), math.ceil(self.o.fit_cap_ratio * P.shape[0]))
        if self.fit.max_control_points is not None:
            cap = min(cap, self.fit.max_control_points)
        options = replace(self.fit, closed=closed, duplicates="drop", constraints=(), max_control_points=min(cap, P.shape[0]))
        result = fit_toolpath((P, O), options)
        if not result.ok:
            freed = replace(options, start_continuity=0, alpha=0.0)
            if freed != options:
                result = fit_toolpath((P, O), freed)
            if not result.ok:
                raise ConvergenceError(result.report.message)
        tolerance = self.fit.tol_position if self.fit.tol_position is not None else FitOptions().tol_position
        check = polyline_deviation(result.tool_tip, result.parameters, P, tolerance)
        if not check.ok:
            k = check.worst
            raise ConvergenceError(f"the fitted curve strays {check.deviation[k]:.4g} mm from the programmed path "
                                   f"near line {lines[k]} (allowed {tolerance:g} + {check.allowance[k]:.3g} mm)")
        spline = result.spline
        ends = spline.position(np.array(spline.domain))
        if np.linalg.norm(ends[0] - P[0]) > 1e-9 or np.linalg.norm(ends[1] - P[-1]) > 1e-9:
            raise ConvergenceError("the fitted curve does not end on the run's end points")
        report = result.report.to_dict(history=False)
        report["max_polyline_deviation"] = check.max_deviation
        feeds = [b.feed for b in run if b.feed is not None]
        return Segment(spline, segment_table(spline, self.o.arc_eps), motion="feed", kind="fitted",
                       feed=min(feeds) if feeds else None, source_lines=tuple(sorted(set(lines))), tool=run[0].tool,
                       fit_report=report)


def _split_long(run: list[Block], factor: float) -> list[list[Block]]:
    """The run cut at blocks longer than ``factor`` times its median block: [sub-run, [long
    block], sub-run, ...] (sub-runs may be empty and are dropped)."""
    if len(run) < 3:
        return [run]
    median = float(np.median([b.length for b in run]))
    out, current = [], []
    for b in run:
        if b.length > factor * median:
            out += [current, [b]] if current else [[b]]
            current = []
        else:
            current.append(b)
    if current:
        out.append(current)
    return out


def _pieces(run: list[Block], limit: int) -> list[list[Block]]:
    if len(run) + 1 <= limit:
        return [run]
    n = math.ceil((len(run) + 1) / limit)
    size = math.ceil(len(run) / n)
    return [run[i:i + size] for i in range(0, len(run), size)]


# -- junctions ----------------------------------------------------------------------------------
def _end_state(segment: Segment, at_end: bool):
    """Unit tip tangent and the tool axis' rate along the tip's arc length at one end."""
    spline = segment.spline
    u = np.array([spline.domain[1] if at_end else spline.domain[0]])
    d = spline.position(u, 1)[0]
    speed = float(np.linalg.norm(d))
    if segment.kind == "reorient" or speed <= 1e-12:
        return None, None
    rate = None
    if spline.has_orientation:
        rate = spline.tool_axis(u, 1)[1][0] / speed
    return d / speed, rate


def _junction(a: Segment, b: Segment, reason: str, tangent: float, line: int) -> Junction:
    ta, ra = _end_state(a, True)
    tb, rb = _end_state(b, False)
    if ta is None or tb is None:
        return Junction("stop", 0.0, reason or f"tool-axis turn (line {line})")
    turn = min(_angle(ta, tb), math.pi)
    if reason:
        return Junction("stop", turn, reason)
    if turn > tangent:
        return Junction("stop", turn, corner_reason(turn, line))
    if ra is not None and rb is not None and float(np.linalg.norm(ra - rb)) > math.tan(tangent):
        return Junction("stop", turn, f"tool-axis rate changes at line {line}")
    return Junction("tangent", turn, "")


def segment_program(blocks, options: SegmentOptions | None = None, fit: FitOptions | None = None) -> SegmentResult:
    """Segment a :class:`BlockProgram` (or a sequence of blocks) into a :class:`Program` (see
    the module doc). Never leaves the programmed path: a fit that cannot be trusted becomes the
    exact lines it came from."""
    options = options or SegmentOptions()
    fit = fit or FitOptions()
    source = blocks.source if isinstance(blocks, BlockProgram) else ""
    block_list = list(blocks.blocks if isinstance(blocks, BlockProgram) else blocks)
    if not block_list:
        raise InputError(f"{source or 'program'}: no blocks to segment")
    classifier = _Classifier(options)
    fitter = _Fitter(options, fit, source, classifier)
    H = fit.tool_axis_length
    items: list[tuple[Segment, Block, Block]] = []
    runs = [part for run in classifier.runs(block_list) for part in _split_long(run, options.line_factor)]
    for run in runs:
        if classifier.collinear(run):
            items.append((_merged_line(run, options, H), run[0], run[-1]))
        elif len(run) + 1 >= options.min_fit_points:
            for piece in _pieces(run, MAX_RUN_POINTS):
                items.extend(fitter.segment(piece))
        else:
            items.extend((_exact(b, options, H), b, b) for b in run)
    segments = [segment for segment, _, _ in items]
    junctions = tuple(_junction(a, b, _hard_break(last, first), classifier.tangent, first.line)
                      for (a, _, last), (b, first, _) in zip(items[:-1], items[1:]))
    counts = {kind: sum(s.kind == kind for s in segments) for kind in KINDS}
    counts["blocks"] = len(block_list)
    counts["stops"] = sum(j.kind == "stop" for j in junctions)
    warnings = tuple(getattr(blocks, "warnings", ())) + tuple(fitter.warnings)
    extra = {"segmentation": {"options": {f: getattr(options, f) for f in options.field_names()}, "counts": counts}}
    program = Program(tuple(segments), junctions, source=source, extra=extra)
    status = SegmentStatus.FALLBACK if fitter.fallbacks else SegmentStatus.OK
    return SegmentResult(program, status, warnings, counts)
