"""Run analysis: the metrics, figures and one-page summary of a recorded or offline run.

    data = extract_run("bags/samples/fan_xy")          # or RunData.from_offline(result, program)
    metrics = compute_metrics(data)                     # RunMetrics: errors, limits, feed, cycle time
    report = write_report(data, "report/")              # summary.md, metrics.json, *.png

Submodules are imported on first use, so ``nurbs-cnc --help`` stays fast.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "RunData": "data", "Coverage": "data", "DiagnosticEvent": "data",
    "RunMetrics": "metrics", "compute_metrics": "metrics", "limit_violations": "metrics",
    "axis_derivatives": "metrics", "LimitViolation": "metrics",
    "extract_run": "extract",
    "ReportOptions": "report", "ReportResult": "report", "bag_report": "report", "write_report": "report",
    "plot_run": "plots", "render_summary": "summary",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'nurbs_cnc.analysis' has no attribute {name!r}")
    return getattr(importlib.import_module(f"nurbs_cnc.analysis.{module}"), name)
