"""The run report: data -> metrics -> figures -> summary, in one call.

    result = bag_report(ReportOptions(bag="bags/samples/fan_xy", output="report"))
    result.status, result.summary_path, result.metrics.base["contour_error_mm_max"]

Writes ``summary.md``, ``metrics.json`` and (unless ``plots`` is off) the PNGs of
:mod:`.plots` into the output directory, replacing earlier files of the same names only.
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from nurbs_cnc.analysis.constraint import constraint_curve_of
from nurbs_cnc.analysis.data import RunData
from nurbs_cnc.analysis.extract import extract_run
from nurbs_cnc.analysis.metrics import LIMIT_TOLERANCE_PCT, RunMetrics, check_limit_tolerance, compute_metrics
from nurbs_cnc.analysis.summary import render_summary
from nurbs_cnc.core.errors import InputError

# nurbs_cnc.analysis.plots is imported when figures are asked for: matplotlib is an optional extra
# (`pip install 'nurbs_cnc[plot]'`), and --no-plots works without it.

__all__ = ["ReportOptions", "ReportResult", "bag_report", "write_report"]

SUMMARY = "summary.md"
METRICS = "metrics.json"


@dataclass(frozen=True)
class ReportOptions:
    """bag: bag directory or .mcap; output: report directory (created); machine: name or
    path (default: the one the run names); namespace: the run's topic namespace (default: found
    by topic names); plots: draw the PNGs (needs the plot extra); settle_tolerance_mm: the
    settling band of the cycle time [mm]; limit_tolerance_pct: how far over a drive limit the
    actual motion must go to count as a violation [%]; cycle: which cycle of a bag that recorded
    several cycle starts (default: the last)."""

    bag: str | Path
    output: str | Path
    machine: str | None = None
    namespace: str | None = None
    plots: bool = True
    settle_tolerance_mm: float = 1e-3
    limit_tolerance_pct: float = LIMIT_TOLERANCE_PCT
    cycle: int | None = None

    def __post_init__(self):
        if not (isinstance(self.settle_tolerance_mm, (int, float)) and math.isfinite(self.settle_tolerance_mm)
                and self.settle_tolerance_mm > 0):
            raise InputError(f"settle tolerance must be a finite number > 0 mm, got {self.settle_tolerance_mm!r}")
        check_limit_tolerance(self.limit_tolerance_pct)     # before the bag is read


@dataclass(frozen=True)
class ReportResult:
    """status: 'complete', or 'incomplete' when the bag was cut short or holds fewer samples
    than the run had; figures: name -> PNG path; notes: what was left out and why."""

    status: str
    output: Path
    summary_path: Path
    metrics_path: Path
    figures: dict
    metrics: RunMetrics
    notes: tuple[str, ...] = field(default_factory=tuple)

    def summary(self) -> str:
        """A few lines for the terminal."""
        base, c = self.metrics.base, self.metrics.coverage
        lines = [f"report          {self.summary_path}  ({self.status})"]
        if c.sample_fraction is not None:
            lines.append(f"samples         {c.samples} of {'>= ' if c.expected_is_lower_bound else ''}"
                         f"{c.expected_samples} ({100 * c.sample_fraction:.4g} % of the run)")
        if not c.complete and c.byte_fraction is not None:
            lines.append(f"recovered       {c.bytes_read} of {c.file_bytes} bytes "
                         f"({100 * c.byte_fraction:.4g} %): {c.damage}")
        tracking = ", ".join(f"{n} {v['max']:.4g} {v['unit']}" for n, v in base["axis_tracking_error"].items())
        lines.append(f"tracking max    {tracking}")
        lines.append(f"contour max     {base['contour_error_mm_max']:.4g} mm")
        lines.append(f"violations      {len(self.metrics.violations)}")
        if self.metrics.realtime is not None and self.metrics.realtime.factor is not None:
            lines.append(f"real-time       {self.metrics.realtime.factor:.4g}x")
        lines += [f"note            {n}" for n in self.notes]
        return "\n".join(lines)


def write_report(data: RunData, output, *, plots: bool = True, settle_tolerance_mm: float = 1e-3,
                 limit_tolerance_pct: float = LIMIT_TOLERANCE_PCT, title: str | None = None) -> ReportResult:
    """Score ``data`` and write its report into ``output``; usable on an offline run too
    (``RunData.from_offline``)."""
    out = Path(output)
    if out.exists() and not out.is_dir():
        raise InputError(f"report output {out} exists and is not a directory")
    metrics = compute_metrics(data, settle_tolerance_mm=settle_tolerance_mm, limit_tolerance_pct=limit_tolerance_pct)
    notes = list(metrics.notes)
    figures = {}
    out.mkdir(parents=True, exist_ok=True)
    if plots:
        from nurbs_cnc.analysis.plots import plot_run, require_matplotlib

        require_matplotlib()            # fail before any work if the extra is missing
        curve, note = constraint_curve_of(data)
        if note:
            notes.append(note)
        figures = plot_run(data, metrics, out, curve)
    if len(notes) != len(metrics.notes):
        metrics = dataclasses.replace(metrics, notes=tuple(notes))
    metrics_path = out / METRICS
    metrics_path.write_text(json.dumps(_finite(metrics.to_dict()), indent=2, allow_nan=False, default=str) + "\n")
    summary_path = out / SUMMARY
    summary_path.write_text(render_summary(data, metrics, figures, title=title))
    c = metrics.coverage
    short = c.expected_samples is not None and not c.expected_is_lower_bound and c.samples < c.expected_samples
    status = "complete" if c.complete and not short and not c.gaps else "incomplete"
    return ReportResult(status, out, summary_path, metrics_path, figures, metrics, tuple(notes))


def bag_report(options: ReportOptions) -> ReportResult:
    """Extract the run recorded in ``options.bag`` and write its report (see module docstring)."""
    if options.plots:
        from nurbs_cnc.analysis.plots import require_matplotlib

        require_matplotlib()
    data = extract_run(options.bag, machine=options.machine, namespace=options.namespace, cycle=options.cycle)
    return write_report(data, options.output, plots=options.plots, settle_tolerance_mm=options.settle_tolerance_mm,
                        limit_tolerance_pct=options.limit_tolerance_pct,
                        title=Path(data.source).name or str(options.bag))


def _finite(value):
    """NaN / inf as null, so metrics.json stays strict JSON (e.g. efforts a bag did not record)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value
