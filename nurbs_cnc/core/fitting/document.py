"""Fit result -> versioned toolpath document (nurbs_cnc.io.toolpath_document), in one call.

The document carries the two splines, the arc-length table the interpolator needs (Sec. 3.5,
adaptive Simpson 3/8 at ``arc_eps``), the fit report and, on request, the feed-correction
polynomial of Sec. 4.2.2 fitted to that table. Each step is one line below, so adding a stage
(or dropping one) does not touch the callers.
"""
from __future__ import annotations

from typing import Mapping

from nurbs_cnc.core.geometry import DoubleSpline, arc_length

__all__ = ["build_document", "DEFAULT_ARC_EPS"]

DEFAULT_ARC_EPS = 1e-12  # the spiral's arc-length tolerance (seed_cases.yaml); cheap enough everywhere


def build_document(result, *, arc_eps: float = DEFAULT_ARC_EPS, fcp_eps: float | None = None,
                   source: Mapping | str | None = None, history: bool = True, extra: Mapping | None = None):
    """The ToolpathDocument of a :class:`~nurbs_cnc.core.fitting.FitResult`.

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
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    table = arc_length(result.tool_tip, arc_eps)
    report = result.report.to_dict(history=history)
    report["length"] = table.length  # the document's length, at arc_eps
    if source is None:
        source = {"id": result.report.source or "fit", "generator": "nurbs_cnc.fit"}
    document = ToolpathDocument.from_spline(
        DoubleSpline(result.tool_tip, result.tool_axis_top), source=source, arc_length=table,
        tool_axis_length=result.report.tool_axis_length, closed=result.report.closed, fit_report=report,
        extra=extra)
    if fcp_eps is not None:  # Sec. 4.2.2, fitted to the table above (the interpolation core's one call)
        from nurbs_cnc.core.interpolation.fcp_fit import attach_feed_correction

        document = attach_feed_correction(document, fcp_eps)
    return document
