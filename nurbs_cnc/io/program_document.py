"""The program document: a whole NC program's segments and junctions as versioned JSON.

The toolpath document (``"format": "nurbs_cnc.toolpath"``) in version 2 holds a program: an
ordered list of segments, each with the fields of a version-1 toolpath document (its double
spline, arc-length table and feed correction polynomial, mm and rad) plus what the program says
about it, and the junctions between them::

    {"format": "nurbs_cnc.toolpath", "version": 2, "units": {"length": "mm", "angle": "rad"},
     "segments": [{"motion": "feed" | "rapid",
                   "kind": "line" | "arc" | "fitted" | "rapid" | "reorient" | "blend",
                   "feed": mm/s | null, "source_lines": [int, ...], "tool": int | null,
                   "degree": p, "knots": [...], "weights": [...] | null, "tool_tip": [[x, y, z], ...],
                   "tool_axis_top": [...] | null, "tool_axis_length": H | null, "length": S,
                   "arc_length": {...}, "feed_correction": {...} | null, "fit_report": {...} | null}, ...],
     "junctions": [{"kind": "stop" | "tangent" | "blend", "turn": rad, "reason": str}, ...],
     "source": {"id": str, ...}, "extra": {...}}

A version-1 document (one fitted toolpath) loads as the one-segment program of
:meth:`Program.single`. Floats round-trip exactly; files are written atomically.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry import arc_length
from nurbs_cnc.core.interpolation.fcp import FeedCorrectionPolynomial
from nurbs_cnc.core.program import Junction, Program, Segment
from nurbs_cnc.io.json_files import first_nonfinite, load_json, read_document, write_text_atomic
from nurbs_cnc.io.toolpath_document import FORMAT, UNITS, ToolpathDocument

__all__ = ["PROGRAM_VERSION", "ProgramDocument", "load_program_document", "toolpath_or_program"]

PROGRAM_VERSION = 2
# Arc-length tolerance for a version-1 document that carries no table (the fitter's default).
V1_ARC_EPS = 1e-12
_KEYS = ("format", "version", "units", "segments", "junctions", "source", "extra")
_SEGMENT_KEYS = ("motion", "kind", "feed", "source_lines", "tool")
_SPLINE_KEYS = ("degree", "knots", "weights", "tool_tip", "tool_axis_top", "tool_axis_length", "length",
                "arc_length", "feed_correction", "fit_report")


def _fcp(data, where: str):
    return None if data is None else FeedCorrectionPolynomial.from_dict(dict(data), where)


def _segment_dict(segment: Segment) -> dict:
    doc = ToolpathDocument.from_spline(segment.spline, source="segment", arc_length=segment.table,
                                       tool_axis_length=segment.tool_axis_length, fit_report=segment.fit_report,
                                       feed_correction=None if segment.fcp is None else segment.fcp.to_dict())
    spline = {k: v for k, v in doc.to_dict().items() if k in _SPLINE_KEYS}
    return {"motion": segment.motion, "kind": segment.kind, "feed": segment.feed,
            "source_lines": list(segment.source_lines), "tool": segment.tool, **spline}


def _segment_from_dict(data, index: int) -> Segment:
    where = f"program document: segments[{index}]"
    if not isinstance(data, Mapping):
        raise InputError(f"{where} must be an object, got {type(data).__name__}")
    unknown = sorted(set(data) - set(_SEGMENT_KEYS) - set(_SPLINE_KEYS))
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}")
    spline_part = {k: data[k] for k in _SPLINE_KEYS if k in data}
    try:
        doc = ToolpathDocument.from_dict({"format": FORMAT, "version": 1, "source": {"id": "segment"}, **spline_part})
    except InputError as error:
        raise InputError(f"{where}: {str(error).removeprefix('toolpath document: ')}") from None
    spline = doc.spline()
    table = doc.arc_length
    if table is None:
        raise InputError(f"{where}: a program segment needs its arc_length table")
    lines = data.get("source_lines", [])
    if not isinstance(lines, list) or not all(isinstance(n, int) and not isinstance(n, bool) for n in lines):
        raise InputError(f"{where}: source_lines must be a list of line numbers")
    tool = data.get("tool")
    if tool is not None and (isinstance(tool, bool) or not isinstance(tool, int)):
        raise InputError(f"{where}: tool must be an integer or null, got {tool!r}")
    try:
        return Segment(spline, table, motion=data.get("motion", "feed"), kind=data.get("kind", "fitted"),
                       feed=data.get("feed"), source_lines=tuple(lines), tool=tool,
                       fcp=_fcp(doc.feed_correction, f"{where}.feed_correction"), fit_report=doc.fit_report)
    except InputError as error:
        raise InputError(f"{where}: {error}") from None


def _junction_from_dict(data, index: int) -> Junction:
    where = f"program document: junctions[{index}]"
    if not isinstance(data, Mapping) or set(data) - {"kind", "turn", "reason"}:
        raise InputError(f"{where} must be an object with kind, turn and reason")
    try:
        return Junction(kind=data.get("kind", "stop"), turn=float(data.get("turn", 0.0)), reason=str(data.get("reason", "")))
    except (InputError, TypeError, ValueError) as error:
        raise InputError(f"{where}: {error}") from None


@dataclass(frozen=True, eq=False)
class ProgramDocument:
    """A :class:`Program` with its document-level ``source`` and ``extra`` (see the module doc)."""

    program: Program
    source: dict = field(default_factory=lambda: {"id": "program"})
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.program, Program):
            raise InputError(f"program document: program must be a Program, got {type(self.program).__name__}")
        source = {"id": self.source} if isinstance(self.source, str) else dict(self.source or {})
        if not isinstance(source.get("id"), str) or not source["id"]:
            raise InputError(f"program document: source must have a non-empty string 'id', got {self.source!r}")
        object.__setattr__(self, "source", source)
        object.__setattr__(self, "extra", dict(self.extra or {}))

    @classmethod
    def from_program(cls, program: Program, *, source: Mapping | str | None = None,
                     extra: Mapping | None = None) -> "ProgramDocument":
        source = source or {"id": program.source or "program"}
        merged = {**dict(program.extra), **dict(extra or {})}
        return cls(program, source, merged)

    # -- JSON ----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": PROGRAM_VERSION, "units": dict(UNITS),
                "segments": [_segment_dict(s) for s in self.program.segments],
                "junctions": [{"kind": j.kind, "turn": j.turn, "reason": j.reason} for j in self.program.junctions],
                "source": self.source, "extra": self.extra}

    @classmethod
    def from_dict(cls, data: Mapping) -> "ProgramDocument":
        """A version-2 program document, or a version-1 toolpath document as one segment."""
        if not isinstance(data, Mapping):
            raise InputError(f"program document must be a JSON object, got {type(data).__name__}")
        if data.get("format") != FORMAT:
            raise InputError(f"not a toolpath document: format = {data.get('format')!r}, expected {FORMAT!r}")
        version = data.get("version")
        if version == 1 and not isinstance(version, bool):
            return cls.from_toolpath(ToolpathDocument.from_dict(data))
        if version != PROGRAM_VERSION or isinstance(version, bool):
            raise InputError(f"unsupported toolpath document version {version!r}; this nurbs_cnc reads versions 1 "
                             f"and {PROGRAM_VERSION}")
        unknown = sorted(set(data) - set(_KEYS))
        if unknown:
            raise InputError(f"program document: unknown key(s) {', '.join(map(repr, unknown))}; put extensions "
                             f"under 'extra'")
        if data.get("units", UNITS) != UNITS:
            raise InputError(f"program document: units {data.get('units')!r} are not supported; expected {UNITS!r}")
        segments, junctions = data.get("segments"), data.get("junctions", [])
        if not isinstance(segments, list) or not isinstance(junctions, list):
            raise InputError("program document: segments and junctions must be lists")
        bad = first_nonfinite(dict(data), "program document")
        if bad:
            raise InputError(f"program document: {bad} is not finite")
        program = Program(tuple(_segment_from_dict(s, i) for i, s in enumerate(segments)),
                          tuple(_junction_from_dict(j, i) for i, j in enumerate(junctions)),
                          source=str((data.get("source") or {}).get("id", "")))
        return cls(program, data.get("source") or {"id": "program"}, data.get("extra") or {})

    @classmethod
    def from_toolpath(cls, document: ToolpathDocument) -> "ProgramDocument":
        """The one-segment program of a version-1 toolpath document."""
        spline = document.spline()
        table = document.arc_length if document.arc_length is not None else arc_length(spline.tool_tip, V1_ARC_EPS)
        program = Program.single(spline, table, kind="fitted", motion="feed",
                                 fcp=_fcp(document.feed_correction, "feed_correction"),
                                 fit_report=document.fit_report)
        program = Program(program.segments, (), source=document.source.get("id", ""))
        return cls(program, document.source, document.extra)

    def to_json(self, indent: int | None = None) -> str:
        data = self.to_dict()
        try:
            return json.dumps(data, allow_nan=False, indent=indent)
        except ValueError as error:
            where = first_nonfinite(data, "document") or "a value"
            raise InputError(f"program document: {where} is not finite: {error}") from None

    @classmethod
    def from_json(cls, text: str | bytes) -> "ProgramDocument":
        return cls.from_dict(load_json(text, "program document"))

    def to_file(self, path: str | os.PathLike) -> Path:
        return write_text_atomic(path, self.to_json())

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "ProgramDocument":
        return read_document(path, "program", cls.from_json)


def load_program_document(path: str | os.PathLike) -> Program:
    """The Program of a toolpath document file (version 1 or 2)."""
    return ProgramDocument.from_file(path).program


def toolpath_or_program(text: str | bytes) -> ToolpathDocument | ProgramDocument:
    """The document of a ``toolpath`` message: a version-1 ToolpathDocument (one fitted toolpath,
    run as it always was) or a version-2 ProgramDocument (a whole part program)."""
    data = load_json(text, "toolpath document")
    if isinstance(data, Mapping) and data.get("version") == PROGRAM_VERSION:
        return ProgramDocument.from_dict(data)
    return ToolpathDocument.from_dict(data)
