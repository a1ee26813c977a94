"""The versioned JSON toolpath document (``toolpath`` topic, CLI files).

One document describes one fitted double-spline toolpath (Sec. 3.3): degree, knots, weights, the
tool-tip and tool-axis-top control points, units, arc length and its (u, s) table (Sec. 3.5), and
sections owned by other stages (fit report, feed correction polynomial) kept as opaque mappings.

Schema, version 1::

    {"format": "nurbs_cnc.toolpath", "version": 1, "units": {"length": "mm", "angle": "rad"},
     "degree": p, "knots": [...], "weights": [...] | null,
     "tool_tip": [[x, y, z], ...] (or [[x, y], ...] for 2-D),
     "tool_axis_top": [[x, y, z], ...] | null, "tool_axis_length": H | null,
     "closed": bool, "length": S | null,
     "arc_length": {"eps": e, "u": [...], "s": [...], "span_s": [...]} | null,
     "fit_report": {...} | null, "feed_correction": {...} | null,
     "source": {"id": str, ...}, "extra": {}}

Floats are written with ``repr`` (Python's json), so they round-trip bit for bit; NaN and
infinity are rejected both ways. ``weights: null`` means all ones. ``span_s`` holds the cumulative
length at every distinct knot.

Documents are made here, not in core (core takes DoubleSpline, ArcLengthTable and
FeedCorrectionPolynomial objects): :func:`from_fit` turns a fit result into a document,
:func:`attach_feed_correction` fits the ``feed_correction`` section, and
:meth:`ToolpathDocument.spline`, ``arc_length`` and :meth:`ToolpathDocument.feed_correction_polynomial`
give the core objects back.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting.result import FitResult
from nurbs_cnc.core.geometry.arclength import ArcLengthTable, arc_length
from nurbs_cnc.core.geometry.basis import distinct_knots
from nurbs_cnc.core.geometry.double_spline import DoubleSpline
from nurbs_cnc.core.geometry.nurbs import NurbsCurve
from nurbs_cnc.core.interpolation.fcp import FeedCorrectionPolynomial
from nurbs_cnc.core.interpolation.fcp_fit import MIN_SEGMENT_POINTS, fit_feed_correction, tightest_feed_correction
from nurbs_cnc.io.json_files import first_nonfinite, load_json, read_document, write_text_atomic

__all__ = ["DEFAULT_ARC_EPS", "FORMAT", "VERSION", "UNITS", "ToolpathDocument", "attach_feed_correction", "from_fit"]

FORMAT = "nurbs_cnc.toolpath"
VERSION = 1
UNITS = {"length": "mm", "angle": "rad"}
DEFAULT_ARC_EPS = 1e-12  # the spiral's arc-length tolerance (seed_cases.yaml); cheap enough everywhere
_KEYS = ("format", "version", "units", "degree", "knots", "weights", "tool_tip", "tool_axis_top",
         "tool_axis_length", "closed", "length", "arc_length", "fit_report", "feed_correction",
         "source", "extra")


def _plain(value):
    """numpy scalars/arrays inside opaque sections -> JSON types (json's ``default`` hook)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def _opaque(value, name: str) -> dict | None:
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise InputError(f"toolpath document: {name} must be an object or null, got {type(value).__name__}")
    try:
        plain = json.loads(json.dumps(dict(value), default=_plain))
    except (TypeError, ValueError) as error:
        raise InputError(f"toolpath document: {name} is not JSON data: {error}") from None
    bad = first_nonfinite(dict(value), name)
    if bad:
        raise InputError(f"toolpath document: {bad} is not finite (NaN/inf cannot be written)")
    return plain


def _finite_number(value, name: str, minimum: float | None = None, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"toolpath document: {name} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"toolpath document: {name} = {x} is not finite")
    if minimum is not None and (x <= minimum if strict else x < minimum):
        raise InputError(f"toolpath document: {name} = {x!r} must be {'>' if strict else '>='} {minimum}")
    return x


@dataclass(frozen=True, eq=False)
class ToolpathDocument:
    """A fitted toolpath as data (see the module docstring for the JSON schema).

    Arrays: ``knots`` (n + p + 2,), ``tool_tip`` (n + 1, 2 or 3) mm, ``weights`` (n + 1,) or None
    (all ones), ``tool_axis_top`` (n + 1, 3) mm or None (3-axis path). ``tool_axis_length`` is
    the offset H used to build the upper spline (Eq. 3.47), mm. Construction validates the whole
    document (the splines are built once and cached), so a document that exists is usable.
    """

    degree: int
    knots: np.ndarray
    tool_tip: np.ndarray
    weights: np.ndarray | None = None
    tool_axis_top: np.ndarray | None = None
    tool_axis_length: float | None = None
    closed: bool = False
    length: float | None = None
    arc_length: ArcLengthTable | None = None
    fit_report: dict | None = None
    feed_correction: dict | None = None
    source: dict = field(default_factory=lambda: {"id": "unnamed"})
    extra: dict = field(default_factory=dict)
    _spline: DoubleSpline = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        if isinstance(self.degree, bool) or not isinstance(self.degree, (int, np.integer)):
            raise InputError(f"toolpath document: degree must be an integer, got {self.degree!r}")
        try:
            tip = NurbsCurve(self.tool_tip, self.knots, int(self.degree), self.weights)
        except InputError as error:
            raise InputError(f"toolpath document: tool_tip spline: {error}") from None
        if tip.dimension not in (2, 3):
            raise InputError(f"toolpath document: tool_tip points must be 2-D or 3-D, got {tip.dimension}-D")
        top = None
        if self.tool_axis_top is not None:
            try:
                top = NurbsCurve(self.tool_axis_top, tip.knots, tip.degree, tip.weights)
            except InputError as error:
                raise InputError(f"toolpath document: tool_axis_top spline: {error}") from None
        try:
            spline = DoubleSpline(tip, top)
        except InputError as error:
            raise InputError(f"toolpath document: {error}") from None
        set_("degree", tip.degree)
        set_("knots", tip.knots)
        set_("tool_tip", tip.control_points)
        set_("weights", tip.weights if tip.is_rational else None)
        set_("tool_axis_top", None if top is None else top.control_points)
        if self.tool_axis_length is not None:
            set_("tool_axis_length", _finite_number(self.tool_axis_length, "tool_axis_length", 0.0, strict=True))
        if not isinstance(self.closed, (bool, np.bool_)):
            raise InputError(f"toolpath document: closed must be true or false, got {self.closed!r}")
        set_("closed", bool(self.closed))
        if self.arc_length is not None and not isinstance(self.arc_length, ArcLengthTable):
            raise InputError("toolpath document: arc_length must be an ArcLengthTable or None")
        if self.arc_length is not None:
            breaks = distinct_knots(tip.knots)
            if self.arc_length.span_u.shape != breaks.shape or np.any(self.arc_length.span_u != breaks):
                raise InputError("toolpath document: arc_length spans do not match the distinct knots")
        if self.length is not None:
            set_("length", _finite_number(self.length, "length", 0.0))
        elif self.arc_length is not None:
            set_("length", self.arc_length.length)
        set_("fit_report", _opaque(self.fit_report, "fit_report"))
        set_("feed_correction", _opaque(self.feed_correction, "feed_correction"))
        source = _opaque(self.source, "source")
        if source is None or not isinstance(source.get("id"), str) or not source["id"]:
            raise InputError(f"toolpath document: source must be an object with a non-empty string 'id', got {self.source!r}")
        set_("source", source)
        set_("extra", _opaque(self.extra if self.extra is not None else {}, "extra"))
        set_("_spline", spline)

    # -- the toolpath --------------------------------------------------------------------------
    def spline(self) -> DoubleSpline:
        """The tool-tip (and tool-axis-top) splines."""
        return self._spline

    @property
    def domain(self) -> tuple[float, float]:
        return self._spline.domain

    @classmethod
    def from_spline(cls, spline: DoubleSpline, *, source: Mapping | str, arc_length: ArcLengthTable | None = None,
                    length: float | None = None, tool_axis_length: float | None = None, closed: bool = False,
                    fit_report: Mapping | None = None, feed_correction: Mapping | None = None,
                    extra: Mapping | None = None) -> "ToolpathDocument":
        """Document of ``spline``; ``source`` is a mapping with an 'id' or just the id string.

        The two splines must share their weights (the schema has one weights list).
        """
        if not isinstance(spline, DoubleSpline):
            raise InputError(f"from_spline needs a DoubleSpline, got {type(spline).__name__}")
        tip, top = spline.tool_tip, spline.tool_axis_top
        if top is not None and np.any(top.weights != tip.weights):
            raise InputError("toolpath document: tool_tip and tool_axis_top weights differ; "
                             "the document stores one weights list")
        return cls(degree=tip.degree, knots=tip.knots, tool_tip=tip.control_points,
                   weights=tip.weights if tip.is_rational else None,
                   tool_axis_top=None if top is None else top.control_points,
                   tool_axis_length=tool_axis_length, closed=closed, length=length, arc_length=arc_length,
                   fit_report=None if fit_report is None else dict(fit_report),
                   feed_correction=None if feed_correction is None else dict(feed_correction),
                   source={"id": source} if isinstance(source, str) else dict(source),
                   extra={} if extra is None else dict(extra))

    def with_arc_length(self, eps: float = 1e-8) -> "ToolpathDocument":
        """A copy with the tool-tip arc length and its (u, s) table computed at ``eps`` (Sec. 3.5)."""
        table = arc_length(self._spline.tool_tip, eps)
        return dataclasses.replace(self, arc_length=table, length=table.length)

    def feed_correction_polynomial(self) -> FeedCorrectionPolynomial | None:
        """The ``feed_correction`` section as the core object (Sec. 4.2.2), or None without one."""
        if self.feed_correction is None:
            return None
        return FeedCorrectionPolynomial.from_dict(self.feed_correction)

    # -- JSON ----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "units": dict(UNITS),
            "degree": self.degree,
            "knots": self.knots.tolist(),
            "weights": None if self.weights is None else self.weights.tolist(),
            "tool_tip": self.tool_tip.tolist(),
            "tool_axis_top": None if self.tool_axis_top is None else self.tool_axis_top.tolist(),
            "tool_axis_length": self.tool_axis_length,
            "closed": self.closed,
            "length": self.length,
            "arc_length": None if self.arc_length is None else self.arc_length.to_dict(),
            "fit_report": self.fit_report,
            "feed_correction": self.feed_correction,
            "source": self.source,
            "extra": self.extra,
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> "ToolpathDocument":
        if not isinstance(data, Mapping):
            raise InputError(f"toolpath document must be a JSON object, got {type(data).__name__}")
        if data.get("format") != FORMAT:
            raise InputError(f"not a toolpath document: format = {data.get('format')!r}, expected {FORMAT!r}")
        version = data.get("version")
        if version != VERSION or isinstance(version, bool):
            raise InputError(f"unsupported toolpath document version {version!r}; this nurbs_cnc reads version {VERSION}")
        unknown = sorted(set(data) - set(_KEYS))
        if unknown:
            raise InputError(f"toolpath document: unknown key(s) {', '.join(map(repr, unknown))}; "
                             f"put extensions under 'extra'")
        units = data.get("units", UNITS)
        if units != UNITS:
            raise InputError(f"toolpath document: units {units!r} are not supported; expected {UNITS!r}")
        for key in ("degree", "knots", "tool_tip"):
            if key not in data:
                raise InputError(f"toolpath document: missing required key {key!r}")
        table = data.get("arc_length")
        if table is not None:
            if not isinstance(table, Mapping):
                raise InputError("toolpath document: arc_length must be an object or null")
            try:
                breaks = distinct_knots(np.asarray(data["knots"], dtype=float))
            except (TypeError, ValueError):
                raise InputError("toolpath document: knots must be a list of numbers") from None
            table = ArcLengthTable.from_dict(table, breaks)
        length = data.get("length")
        if length is not None:
            length = _finite_number(length, "length", 0.0)
        return cls(degree=data["degree"], knots=data["knots"], tool_tip=data["tool_tip"],
                   weights=data.get("weights"), tool_axis_top=data.get("tool_axis_top"),
                   tool_axis_length=data.get("tool_axis_length"), closed=data.get("closed", False),
                   length=length, arc_length=table, fit_report=data.get("fit_report"),
                   feed_correction=data.get("feed_correction"), source=data.get("source", {}),
                   extra=data.get("extra") or {})

    def to_json(self, indent: int | None = None) -> str:
        """The document as JSON text (exact float round trip; NaN/inf never written)."""
        try:
            return json.dumps(self.to_dict(), allow_nan=False, indent=indent, default=_plain)
        except ValueError as error:
            where = first_nonfinite(self.to_dict(), "document") or "a value"
            raise InputError(f"toolpath document: {where} is not finite: {error}") from None

    @classmethod
    def from_json(cls, text: str | bytes) -> "ToolpathDocument":
        return cls.from_dict(load_json(text, "toolpath document"))

    def to_file(self, path: str | os.PathLike) -> Path:
        """Write atomically (see :func:`nurbs_cnc.io.json_files.write_text_atomic`)."""
        return write_text_atomic(path, self.to_json())

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "ToolpathDocument":
        return read_document(path, "toolpath", cls.from_json)


def from_fit(result: FitResult, *, arc_eps: float = DEFAULT_ARC_EPS, fcp_eps: float | None = None,
             source: Mapping | str | None = None, history: bool = True,
             extra: Mapping | None = None) -> ToolpathDocument:
    """The document of a :class:`~nurbs_cnc.core.fitting.FitResult`: the two splines, the (u, s)
    table the interpolator needs (Sec. 3.5, adaptive Simpson 3/8 at ``arc_eps``), the fit report
    and, with ``fcp_eps``, the feed-correction section (Sec. 4.2.2) fitted to that table.

    Parameters
    ----------
    result : FitResult
    arc_eps : float
        Tolerance of the arc-length quadrature (Eq. 3.59) for the (u, s) table and the length.
    fcp_eps : float or None
        If given, the feed-correction polynomial is fitted to the table with this mean-square
        tolerance (Eq. 4.17, [u]^2) and stored in ``feed_correction``.
    source : mapping or str, optional
        Default: ``{"id": <the CL source or 'fit'>, "generator": "nurbs_cnc.fit"}``.
    history : bool
        Keep the per-iteration history in the fit report.
    """
    if not isinstance(result, FitResult):
        raise InputError(f"from_fit needs a FitResult, got {type(result).__name__}")
    table = arc_length(result.tool_tip, arc_eps)
    report = result.report.to_dict(history=history)
    report["length"] = table.length  # the document's length, at arc_eps
    if source is None:
        source = {"id": result.report.source or "fit", "generator": "nurbs_cnc.fit"}
    document = ToolpathDocument.from_spline(
        result.spline, source=source, arc_length=table, tool_axis_length=result.report.tool_axis_length,
        closed=result.report.closed, fit_report=report, extra=extra)
    return document if fcp_eps is None else attach_feed_correction(document, fcp_eps)


def attach_feed_correction(document: ToolpathDocument, eps_mse: float = 1e-12, *,
                           arc_length_eps: float | None = None, keep_existing: bool = False,
                           loosen: bool = False) -> ToolpathDocument:
    """A copy of ``document`` with its ``feed_correction`` section fitted to its (u, s) table
    (:func:`~nurbs_cnc.core.interpolation.fit_feed_correction`, Eq. 4.9-4.18).

    The arc-length table must be present unless ``arc_length_eps`` is given, in which case a
    missing table is computed at that eps_S first (the thesis uses eps_S = eps_MSE = 1e-12).
    ``keep_existing``: leave a document that already has a feed_correction section as it is.
    ``loosen``: where the table cannot support ``eps_mse`` the FCP takes the tightest eps it does
    (:func:`~nurbs_cnc.core.interpolation.fcp_fit.tightest_feed_correction`; its ``eps_mse`` says
    which) instead of raising, so a converged fit is not thrown away for it.
    """
    if not isinstance(document, ToolpathDocument):
        raise InputError(f"attach_feed_correction needs a ToolpathDocument, got {type(document).__name__}")
    if keep_existing and document.feed_correction is not None:
        return document
    if document.arc_length is None and arc_length_eps is not None:
        document = document.with_arc_length(arc_length_eps)
    if document.arc_length is None:
        raise InputError("the toolpath document has no arc_length table (u_i, s_i) to fit the feed correction "
                         "polynomial to; add it first (ToolpathDocument.with_arc_length(eps))")
    curve = document.spline().tool_tip
    if not loosen:
        fcp = fit_feed_correction(curve, document.arc_length, eps_mse)
        return dataclasses.replace(document, feed_correction=fcp.to_dict())
    table = document.arc_length
    if table.u.size < MIN_SEGMENT_POINTS:  # a straight line: too few breakpoints to fit a segment to
        table = arc_length(curve, table.eps, min_points=2 * MIN_SEGMENT_POINTS)
    fcp = tightest_feed_correction(curve, table, eps_mse)
    return dataclasses.replace(document, arc_length=table, feed_correction=fcp.to_dict())
