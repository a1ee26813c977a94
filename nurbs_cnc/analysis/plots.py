"""PNG figures of a run (matplotlib, the ``plot`` extra, imported only when drawing).

* ``path.png``     tool path: reference against actual, and the error magnified (Fig. 4.19, 4.27);
* ``feed.png``     feed against the constraint curve over the displacement (Fig. 4.16-4.17), and
                   the feed fluctuation of the reference and the actual tool over time (Fig. 4.14, 4.29);
* ``axes.png``     per axis velocity, acceleration and jerk of the actual motion against the
                   limits, violations marked (Fig. 4.19, 4.25);
* ``errors.png``   axis tracking errors and the contour error (Eq. 4.95), or for five axes the
                   tool-tip and orientation errors (Fig. 4.26, 4.28);
* ``program.png``  a part program's segments in X-Y and X-Z (cuts solid, rapids dashed, stops
                   marked) with the actual tool path (part programs only).

Figures are drawn on ``matplotlib.figure.Figure`` objects with the Agg canvas, never through
pyplot, so drawing touches no global backend state.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from nurbs_cnc.analysis.data import RunData
from nurbs_cnc.analysis.metrics import KINDS, RunMetrics, axis_derivatives, contour_distance, tracking_error
from nurbs_cnc.core.control.contour import contour_error
from nurbs_cnc.core.errors import NurbsCncError
from nurbs_cnc.core.feed import CONSTRAINTS

# matplotlib is an optional extra (`pip install 'nurbs_cnc[plot]'`): imported where a figure is drawn.

__all__ = ["FIGURES", "PROGRAM_FIGURE", "MissingPlotExtra", "plot_program", "plot_run", "require_matplotlib"]

FIGURES = ("path", "feed", "axes", "errors")
PROGRAM_FIGURE = "program"
#: Samples per segment of the program figure (segments are drawn from their own NURBS).
_SEGMENT_SAMPLES = 64
_DPI = 110


class MissingPlotExtra(NurbsCncError):
    """matplotlib is not installed."""


def require_matplotlib():
    """The ``matplotlib.figure`` module, or MissingPlotExtra naming the extra to install."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
        from matplotlib import figure
    except ImportError:
        raise MissingPlotExtra("the report's plots need matplotlib: install the plot extra "
                               "(pip install 'nurbs_cnc[plot]'), or pass --no-plots for the summary alone") from None
    return figure


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = require_matplotlib().Figure(figsize=(width, height), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    fig.savefig(path, format="png")
    return path


def _nice(x: float) -> float:
    """The 1-2-5 number at or below x > 0."""
    exponent = np.floor(np.log10(x))
    mantissa = x / 10**exponent
    return float(next(m for m in (5, 2, 1) if m <= mantissa) * 10**exponent)


def _envelope(t: np.ndarray, y: np.ndarray, points: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """At most ~2 ``points`` samples of a long line that keep each bucket's minimum and maximum
    (in time order), so peaks and limit violations stay visible; short lines pass through."""
    if t.size <= 2 * points:
        return t, y
    width = t.size // points
    n = width * points
    buckets = y[:n].reshape(points, width)
    base = np.arange(points) * width
    i_lo, i_hi = base + np.argmin(buckets, axis=1), base + np.argmax(buckets, axis=1)
    index = np.column_stack([np.minimum(i_lo, i_hi), np.maximum(i_lo, i_hi)]).ravel()
    if n < t.size:                                  # the tail bucket
        tail = n + np.array(sorted({int(np.argmin(y[n:])), int(np.argmax(y[n:]))}))
        index = np.concatenate([index, tail])
    return t[index], y[index]


def _normal_error(ref: np.ndarray, act: np.ndarray) -> np.ndarray:
    """actual - reference without its component along the reference tangent (N, 3): what moves
    the tool off the path; the lag along it is left out. Where the reference rests, all of it."""
    tangent = np.gradient(ref, axis=0)
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    unit = np.divide(tangent, norm, out=np.zeros_like(tangent), where=norm > 1e-12 * max(float(norm.max()), 1e-300))
    error = act - ref
    return error - np.einsum("ij,ij->i", error, unit)[:, None] * unit


def plot_path(data: RunData, metrics: RunMetrics, path: Path) -> Path:
    ref, act = data.tool_reference, data.tool_position
    fig = _figure(11, 5)
    left, right = fig.subplots(1, 2)
    title = "X-Y" if data.machine.kinematics == "xy_table" else "X-Y projection of the tool tip"
    left.plot(ref[:, 0], ref[:, 1], lw=1.4, color="0.35", label="reference")
    left.plot(act[:, 0], act[:, 1], lw=0.9, ls="--", color="C0", label="actual")
    left.set(title=f"tool path ({title})", xlabel="x [mm]", ylabel="y [mm]", aspect="equal")
    left.legend(loc="upper right")
    error = _normal_error(ref, act)
    size = float(np.max(np.ptp(ref[:, :2], axis=0))) or 1.0
    peak = float(np.max(np.linalg.norm(error, axis=1)))
    gain = max(_nice(0.05 * size / peak), 1.0) if peak > 0 else 1.0
    magnified = ref + gain * error
    right.plot(ref[:, 0], ref[:, 1], lw=1.4, color="0.35", label="reference")
    right.plot(magnified[:, 0], magnified[:, 1], lw=0.9, color="C3",
               label=f"actual, error normal to the path x {gain:g}")
    k = int(np.argmax(contour_distance(data)))
    right.plot(magnified[k, 0], magnified[k, 1], "kx", ms=8,
               label=f"max contour error {metrics.base['contour_error_mm_max'] * 1e3:.4g} um")
    right.set(title="error magnified", xlabel="x [mm]", ylabel="y [mm]", aspect="equal")
    right.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def plot_feed(data: RunData, metrics: RunMetrics, curve, path: Path) -> Path:
    fig = _figure(11, 7.5)
    top, bottom = fig.subplots(2, 1)
    if curve is not None:

        cap = 1.6 * float(np.max(curve.feed))
        for i, name in enumerate(CONSTRAINTS):
            values = curve.limits[i]
            if np.all(~np.isfinite(values)) or name == "feed":
                continue
            top.plot(curve.s, np.where(np.isfinite(values), np.minimum(values, cap), np.nan), lw=0.7, alpha=0.6,
                     label=f"{name} limit")
        top.plot(curve.s, curve.nominal, color="k", lw=1.2, label="constraint curve, full A_max, J_max (Fig. 4.16)")
        top.plot(curve.s, curve.feed, color="0.6", lw=1.0, ls=":", label="cruise limit (no tangential a, j)")
    if data.feed is not None:
        profile = data.feed.profile
        t = np.linspace(0.0, profile.duration, 4000)
        top.plot(profile.s(t), profile.f(t), color="C0", lw=1.6, label="planned feed (Fig. 4.17)")
    if metrics.feed is not None and data.s is not None:
        s_mid = data.s[1:-1]
        top.plot(s_mid, metrics.feed.reference.feed, color="C2", lw=0.8, ls="--", label="reference feed (Eq. 4.93)")
        top.plot(s_mid, metrics.feed.actual.feed, color="C3", lw=0.8, alpha=0.8, label="actual feed")
        t_mid = data.time[1:-1]
        bottom.plot(t_mid, metrics.feed.reference.percent, color="C2", lw=0.8, label="reference")
        bottom.plot(t_mid, metrics.feed.actual.percent, color="C3", lw=0.8, alpha=0.8, label="actual")
        cruise = metrics.feed.cruise
        if cruise.any():
            bottom.fill_between(t_mid, 0, 1, where=cruise, color="0.9", transform=bottom.get_xaxis_transform(),
                                label="cruise segments")
        bottom.set(ylabel=f"fluctuation [% of {metrics.feed.reference.reference_feed:.4g} mm/s]")
        bottom.legend(loc="upper right", fontsize=8)
    else:
        bottom.text(0.5, 0.5, "no feed profile in the run: fluctuation not computed", ha="center",
                    transform=bottom.transAxes)
    top.set(title="feed against the constraint curve", xlabel="s [mm]", ylabel="feed [mm/s]")
    top.set_ylim(bottom=0)
    if top.get_legend_handles_labels()[0]:
        top.legend(loc="upper right", fontsize=7, ncol=2)
    else:
        top.text(0.5, 0.5, "no feed profile or toolpath in the run", ha="center", transform=top.transAxes)
    bottom.set(title="feed fluctuation (Eq. 4.93-4.94)", xlabel="t [s]")
    return _save(fig, path)


def plot_axes(data: RunData, metrics: RunMetrics, path: Path) -> Path:
    names = data.axis_names
    fig = _figure(3.2 * len(names) + 1, 7.5)
    grid = np.asarray(fig.subplots(3, len(names), squeeze=False))
    actual = axis_derivatives(data.actual, data.sample_time, float(data.time[0]))
    reference = axis_derivatives(data.axis_reference, data.sample_time, float(data.time[0]))
    for col, spec in enumerate(data.machine.axes):
        for row, kind in enumerate(KINDS):
            ax = grid[row, col]
            t, values = actual.of(kind)
            t_ref, values_ref = reference.of(kind)
            ax.plot(*_envelope(t_ref, values_ref[:, col]), color="0.6", lw=0.7, label="reference")
            ax.plot(*_envelope(t, values[:, col]), color="C0", lw=0.8, label="actual")
            limit = getattr(spec, kind)
            ax.axhline(limit, color="C3", ls="--", lw=0.8)
            ax.axhline(-limit, color="C3", ls="--", lw=0.8, label="limit")
            over = [v for v in metrics.violations if v.axis == spec.name and v.kind == kind]
            if over:
                ax.plot([v.t_peak for v in over], [v.peak for v in over], "rx", ms=6, label=f"{len(over)} violations")
            unit = {"mm": "mm", "rad": "rad"}[spec.unit]
            ax.set_ylabel(f"{kind} [{unit}/s{'' if row == 0 else f'^{row + 1}'}]", fontsize=8)
            if row == 0:
                ax.set_title(f"axis {spec.name}")
            if row == 2:
                ax.set_xlabel("t [s]")
            ax.tick_params(labelsize=7)
            if col == 0 or over:
                ax.legend(loc="upper right", fontsize=6)
    return _save(fig, path)


def plot_errors(data: RunData, metrics: RunMetrics, path: Path) -> Path:
    t = data.time
    e = tracking_error(data)
    fig = _figure(11, 7)
    top, bottom = fig.subplots(2, 1, sharex=True)
    rotary = False
    for i, spec in enumerate(data.machine.axes):
        if spec.unit == "mm":
            top.plot(t, e[:, i] * 1e3, lw=0.8, label=f"E_{spec.name}")
        else:
            rotary = True
    top.set(title="axis tracking error (reference - actual)", ylabel="linear axes [um]")
    if rotary:
        twin = top.twinx()
        for i, spec in enumerate(data.machine.axes):
            if spec.unit == "rad":
                twin.plot(t, e[:, i] * 1e3, lw=0.8, ls="--", color=f"C{i}", label=f"E_{spec.name}")
        twin.set_ylabel("rotary axes [mrad] (dashed)")
        twin.legend(loc="lower right", fontsize=8)
    top.legend(loc="upper right", fontsize=8)
    bottom.plot(t, contour_distance(data) * 1e3, color="k", lw=0.8, label="distance to the reference path")
    if data.machine.kinematics == "xy_table":
        eps = contour_error(data.axis_reference[:, :2], data.actual[:, :2], data.axis_reference_velocity[:, :2])
        bottom.plot(t, eps * 1e3, color="C3", lw=0.8, alpha=0.8, label="contour error Eq. 4.95")
        bottom.set(title="contour error", ylabel="[um]")
    else:
        tip = np.linalg.norm(data.tool_reference - data.tool_position, axis=1)
        bottom.plot(t, tip * 1e3, color="C0", lw=0.8, label="tool-tip tracking error")
        cos = np.clip(np.einsum("ij,ij->i", data.tool_reference_axis, data.tool_axis), -1.0, 1.0)
        twin = bottom.twinx()
        twin.plot(t, np.arccos(cos) * 1e3, color="C1", lw=0.8, ls="--", label="orientation error")
        twin.set_ylabel("orientation [mrad] (dashed)")
        twin.legend(loc="lower right", fontsize=8)
        bottom.set(title="tool tip and orientation error (forward kinematics)", ylabel="[um]")
    bottom.set_xlabel("t [s]")
    bottom.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def _segment_points(segment) -> np.ndarray:
    u = np.linspace(*segment.spline.domain, _SEGMENT_SAMPLES if segment.kind in ("arc", "fitted") else 2)
    points = segment.spline.position(u)
    return np.column_stack([points, np.zeros(len(u))]) if points.shape[1] == 2 else points


def plot_program(data: RunData, program, path: Path) -> Path:
    """The program as programmed, each segment from its own NURBS: cuts solid, rapids dashed,
    stop junctions dotted; the actual tool path over it (X-Y and X-Z)."""
    fig = _figure(12, 5.5)
    views = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.4, 1]})
    stops = [j.kind == "stop" for j in program.junctions]
    ends = np.array([seg.end_points()[1] for seg, stop in zip(program.segments, stops) if stop]).reshape(-1, 3)
    for ax, (i, j), label in zip(views, ((0, 1), (0, 2)), ("X-Y", "X-Z")):
        drawn = set()
        for segment in program.segments:
            points = _segment_points(segment)
            rapid = segment.motion == "rapid"
            name = "rapid (G0)" if rapid else "cut"
            ax.plot(points[:, i], points[:, j], color="C1" if rapid else "0.25", lw=0.8 if rapid else 1.3,
                    ls="--" if rapid else "-", label=None if name in drawn else name, zorder=2)
            drawn.add(name)
        if ends.size:
            ax.plot(ends[:, i], ends[:, j], ".", color="C3", ms=4, label="stop", zorder=3)
        ax.plot(data.tool_position[:, i], data.tool_position[:, j], color="C0", lw=0.6, alpha=0.6, label="actual",
                zorder=1)
        ax.set(title=f"program ({label}): {len(program.segments)} segments", xlabel="xyz"[i] + " [mm]",
               ylabel="xyz"[j] + " [mm]", aspect="equal")
        ax.legend(loc="upper right", fontsize=7)
    return _save(fig, path)


def plot_run(data: RunData, metrics: RunMetrics, directory, curve=None) -> dict[str, Path]:
    """Draw every figure into ``directory``; returns name -> PNG path (names in :data:`FIGURES`,
    and :data:`PROGRAM_FIGURE` for a part program)."""
    require_matplotlib()
    out = Path(directory)
    figures = {"path": plot_path(data, metrics, out / "path.png"),
               "feed": plot_feed(data, metrics, curve, out / "feed.png"),
               "axes": plot_axes(data, metrics, out / "axes.png"),
               "errors": plot_errors(data, metrics, out / "errors.png")}
    if data.program is not None:
        figures[PROGRAM_FIGURE] = plot_program(data, data.program, out / "program.png")
    return figures
