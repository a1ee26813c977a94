"""The one-page Markdown summary of a run: status, cycle time, feed, errors, limits, real time,
figures. Every number is a field of :class:`RunMetrics` printed with :func:`number`."""
from __future__ import annotations

from pathlib import Path

from nurbs_cnc.analysis.data import RunData
from nurbs_cnc.analysis.metrics import KINDS, RunMetrics

__all__ = ["DIGITS", "number", "render_summary"]

DIGITS = 6
MAX_LISTED = 20


def number(value, digits: int = DIGITS) -> str:
    """``value`` with ``digits`` significant digits ('-' for None)."""
    if value is None:
        return "-"
    return f"{value:.{digits}g}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _status(data: RunData, metrics: RunMetrics) -> list[str]:
    c = metrics.coverage
    lines = []
    if not c.complete:
        lines.append(f"**INCOMPLETE BAG** - the recorder did not finish it; read up to the last complete chunk "
                     f"({c.damage}).")
        if c.byte_fraction is not None:
            lines.append(f"Recovered {c.bytes_read} of {c.file_bytes} bytes ({number(100 * c.byte_fraction, 4)} %).")
    if c.expected_samples:
        bound = " at least" if c.expected_is_lower_bound else ""
        lines.append(f"Samples: {c.samples} of{bound} {c.expected_samples} expected "
                     f"({number(100 * c.sample_fraction, 4)} % of the run).")
    else:
        lines.append(f"Samples: {c.samples} (the expected count is unknown).")
    for stream, k in c.gaps:
        lines.append(f"Stream {stream} misses sample {k}; the analysis stops before it.")
    states = [f"{node}: {state.get('state')}" + (f" ({state['reason']})" if state.get("reason") else "")
              for node, state in sorted(data.run_states.items())]
    if states:
        lines.append("Run state: " + "; ".join(states) + ".")
    return lines


def _errors(data: RunData, metrics: RunMetrics) -> list[str]:
    base = metrics.base
    rows = []
    for name in data.axis_names:
        e = base["axis_tracking_error"][name]
        rows.append([name, number(e["max"]), number(e["rms"]), number(metrics.peak_times["axis_tracking_error"][name]),
                     e["unit"]])
    lines = ["## Tracking and contour errors", ""] + _table(["axis", "max abs", "rms", "at t [s]", "unit"], rows)
    tip = base["tool_tip_tracking_error_mm"]
    lines += ["", f"- tool-tip tracking error: max {number(tip['max'])} mm "
              f"(at {number(metrics.peak_times['tool_tip_tracking_error'])} s), rms {number(tip['rms'])} mm",
              f"- contour error (distance to the reference path): max {number(base['contour_error_mm_max'])} mm "
              f"(at {number(metrics.peak_times['contour_error'])} s)"]
    if "contour_error_eq_4_95_mm_max" in base:
        lines.append(f"- contour error Eq. 4.95: max {number(base['contour_error_eq_4_95_mm_max'])} mm "
                     f"(at {number(metrics.peak_times['contour_error_eq_4_95'])} s)")
    if data.machine.kinematics != "xy_table":
        lines.append(f"- orientation error: max {number(base['orientation_error_rad_max'])} rad")
    lines.append(f"- final tool-tip error: {number(base['final_tool_tip_error_mm'])} mm; path length reference "
                 f"{number(base['reference_length_mm'])} mm, actual {number(base['actual_length_mm'])} mm")
    return lines


def _limits(data: RunData, metrics: RunMetrics) -> list[str]:
    rows = []
    for spec in data.machine.axes:
        entry = metrics.base["limits_actual"][spec.name]
        cells = [spec.name]
        for kind in KINDS:
            peak = entry[kind]
            cells.append(f"{number(peak['max'])} / {number(peak['limit'])} ({number(100 * peak['ratio'], 4)} %)")
        cells.append(str(entry.get("stroke_samples_out", "-")))
        rows.append(cells)
    lines = ["## Limits of the actual motion", "",
             f"Peak |value| / limit per axis (finite differences of the {metrics.actual_source} positions; "
             "units mm or rad per s^k).", ""]
    lines += _table(["axis", "velocity", "acceleration", "jerk", "samples off stroke"], rows)
    v = metrics.violations
    over = (f" (more than {number(metrics.limit_tolerance_pct)} % over a limit)" if metrics.limit_tolerance_pct
            else " (over a limit)")
    lines += ["", f"**{len(v)} limit violation{'s' if len(v) != 1 else ''}**{over}:" if v
              else f"**No limit violation**{over}."]
    if v:
        lines.append("")
        listed = [[x.axis, x.kind, f"{number(x.t_start)} - {number(x.t_end)}", number(x.t_peak), number(x.peak),
                   number(x.limit), str(x.samples)] for x in v[:MAX_LISTED]]
        lines += _table(["axis", "kind", "t [s]", "peak at [s]", "peak", "limit", "samples"], listed)
        if len(v) > MAX_LISTED:
            lines.append(f"... and {len(v) - MAX_LISTED} more in metrics.json.")
    return lines


def _feed(metrics: RunMetrics) -> list[str]:
    lines = ["## Feed", ""]
    if metrics.feed is None:
        return lines + ["Not computed: " + "; ".join(n for n in metrics.notes if "feed" in n)]
    f = metrics.feed.to_dict()
    ref, act = f["reference"], f["actual"]
    rows = [["reference (interpolator, Table 4.1)", number(ref["max_percent"]), number(ref["mean_percent"]),
             number(f["reference_cruise"]["max_percent"])],
            ["actual tool (Fig. 4.29)", number(act["max_percent"]), number(act["mean_percent"]),
             number(f["actual_cruise"]["max_percent"])]]
    lines.append(f"Feed fluctuation (Eq. 4.93-4.94) in % of {number(ref['reference_feed_mm_s'])} mm/s, the largest "
                 "commanded feed.")
    lines.append("")
    return lines + _table(["feed of", "max %", "mean %", "max % on cruise segments"], rows)


def _program(metrics: RunMetrics) -> list[str]:
    """The per-segment table of a part program's run (the first MAX_LISTED rows)."""
    table = metrics.program
    lines = ["## Program segments", "",
             f"{table['n_segments']} segments ({table['rapids']} rapids) in one cycle start, "
             f"{number(table['cycle_time_s'])} s scheduled; largest contour error while cutting "
             f"{number(table['cutting_contour_error_mm_max'] * 1e3)} um.", ""]
    rows = []
    for r in table["segments"][:MAX_LISTED]:
        lines_span = "-".join(str(n) for n in dict.fromkeys(r["lines"])) or "-"
        rows.append([str(r["segment"]), r["kind"], lines_span, number(r["length_mm"]),
                     "-" if r["feed_mm_s"] is None else number(r["feed_mm_s"]), number(r["time_s"]),
                     "-" if r["tracking_error_mm_max"] is None else number(r["tracking_error_mm_max"] * 1e3),
                     "-" if r["contour_error_mm_max"] is None else number(r["contour_error_mm_max"] * 1e3)])
    lines += _table(["segment", "kind", "source lines", "length [mm]", "programmed feed [mm/s]", "time [s]",
                     "max tracking [um]", "max contour [um]"], rows)
    if len(table["segments"]) > MAX_LISTED:
        lines += ["", f"{len(table['segments']) - MAX_LISTED} more segments in metrics.json."]
    return lines


def render_summary(data: RunData, metrics: RunMetrics, figures: dict[str, Path] | None = None,
                   title: str | None = None) -> str:
    """The Markdown text; ``figures`` name -> PNG path (linked relative to the summary)."""
    machine = data.machine
    cycle = metrics.cycle
    lines = [f"# Run report: {title or data.source or 'run'}", "",
             f"Machine **{machine.name}** ({machine.kinematics}, axes {', '.join(machine.axis_names)}, "
             f"Ts {number(machine.sample_time * 1e3)} ms)."]
    if data.toolpath is not None:
        lines[-1] += f" Toolpath {data.toolpath.source.get('id', 'unnamed')}."
    lines += [""] + _status(data, metrics) + [""]
    lines += ["## Cycle time", ""]
    lines += _table(["programmed (feed profile)", "reference motion",
                     f"settling to {number(cycle.tolerance_mm * 1e3)} um", "recorded"],
                    [[f"{number(cycle.programmed_s)} s", f"{number(cycle.reference_motion_s)} s",
                      f"{number(cycle.settling_s)} s" if cycle.settling_s is not None else "not settled",
                      f"{number(cycle.run_s)} s"]])
    lines += [""] + _feed(metrics) + [""] + _errors(data, metrics) + [""] + _limits(data, metrics) + [""]
    if metrics.program is not None:
        lines += _program(metrics) + [""]
    lines += ["## Real time", ""]
    rt = metrics.realtime
    if rt is None:
        lines.append("Offline run: no wall-clock times.")
    else:
        lines.append(f"Real-time factor {number(rt.factor, 4)} ({number(rt.sim_s)} simulated s in {number(rt.wall_s)} "
                     f"wall s; longest wall step {number(rt.max_step_wall_s * 1e3, 4)} ms)."
                     + (f" Reported on /diagnostics: {number(rt.reported, 4)}." if rt.reported is not None else ""))
    alarms, seen = [], set()
    for d in data.diagnostics:          # a periodic status repeats its warning every second: list it once
        if d.level >= 1 and (d.name, d.level, d.message) not in seen:
            seen.add((d.name, d.level, d.message))
            alarms.append(d)
    if alarms:
        lines += ["", "## Diagnostics (warnings and errors)", ""]
        lines += _table(["t [s]", "level", "name", "message"],
                        [[number(d.t), {1: "WARN", 2: "ERROR", 3: "STALE"}.get(d.level, str(d.level)), d.name,
                          d.message.replace("|", "/")] for d in alarms[:MAX_LISTED]])
    if metrics.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in metrics.notes]
    if figures:
        lines += ["", "## Figures", ""]
        for name, path in figures.items():
            lines += [f"![{name}]({Path(path).name})", ""]
    return "\n".join(lines).rstrip() + "\n"
