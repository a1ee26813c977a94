"""``nurbs-cnc info FILE [--spans] [--json]``: describe a toolpath or program document.

A toolpath (version 1): degree, control points, knots, domain, closed, length (computed when the
document has none), the fit report summary if present and, with ``--spans``, the length of every
knot span. A program (version 2): its segments (kind, motion, length, feed, source lines, control
points) and the junctions between them (stop or tangent, turn, reason).
"""
from __future__ import annotations

import argparse
import math

# Tolerance for a length the document does not carry (the thesis' "true length" eps, Sec. 3.5).
INFO_EPS = 1e-8
_LIST_LIMIT = 12

HELP = "describe a toolpath document (degree, knots, length, spans)"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "info", help=HELP,
        description="Describe a toolpath document.", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("file", metavar="FILE", help="toolpath document (JSON)")
    parser.add_argument("--spans", action="store_true", help="also list the arc length of every knot span")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.set_defaults(func=run)


def summarize(document, spans: bool = False) -> dict:
    """The facts ``info`` prints, as a JSON-ready mapping."""
    import numpy as np

    from nurbs_cnc.core.geometry import arc_length

    spline = document.spline()
    tip = spline.tool_tip
    table = document.arc_length
    if document.length is not None:
        length, length_source = document.length, "document"
    else:
        table = arc_length(tip, INFO_EPS)
        length, length_source = table.length, f"computed (eps {INFO_EPS:g})"
    breaks = tip.breakpoints()
    out = {
        "source": document.source,
        "degree": tip.degree,
        "dimension": tip.dimension,
        "axes": "5-axis (tool tip + tool axis)" if spline.has_orientation else f"{tip.dimension}-D tool tip",
        "rational": tip.is_rational,
        "control_points": tip.n_control_points,
        "tool_tip": tip.control_points.tolist(),
        "tool_axis_top": None if document.tool_axis_top is None else document.tool_axis_top.tolist(),
        "weights": None if document.weights is None else document.weights.tolist(),
        "knots": tip.knots.tolist(),
        "distinct_knots": int(breaks.size),
        "domain": list(tip.domain),
        "closed": document.closed,
        "length_mm": length,
        "length_source": length_source,
        "tool_axis_length_mm": document.tool_axis_length,
        "fit_report": _scalars(document.fit_report),
        "feed_correction": document.feed_correction is not None,
    }
    if spans:
        if table is None:
            table = arc_length(tip, INFO_EPS)
        span_s = np.asarray(table.span_s)
        out["spans_eps"] = table.eps
        out["spans"] = [
            {"index": i, "u_start": float(table.span_u[i]), "u_end": float(table.span_u[i + 1]),
             "length_mm": float(span_s[i + 1] - span_s[i]), "cumulative_mm": float(span_s[i + 1])}
            for i in range(span_s.size - 1)
        ]
    return out


def _scalars(report):
    """Top-level numbers, strings and booleans of an opaque report (its summary)."""
    if report is None:
        return None
    return {k: v for k, v in report.items() if isinstance(v, (int, float, str, bool)) or v is None}


def _short(values, fmt="{:.6g}") -> str:
    items = [fmt.format(v) if not isinstance(v, list) else "(" + ", ".join(fmt.format(x) for x in v) + ")"
             for v in values]
    if len(items) > _LIST_LIMIT:
        items = items[: _LIST_LIMIT // 2] + [f"... ({len(items) - _LIST_LIMIT} more) ..."] + items[-_LIST_LIMIT // 2:]
    return "[" + ", ".join(items) + "]"


def format_summary(info: dict) -> str:
    lines = [
        f"source:          {info['source'].get('id')}",
        f"toolpath:        {info['axes']}, degree {info['degree']}, "
        f"{'rational' if info['rational'] else 'non-rational'}",
        f"control points:  {info['control_points']}  {_short(info['tool_tip'])}",
    ]
    if info["tool_axis_top"] is not None:
        lines.append(f"tool axis top:   {_short(info['tool_axis_top'])}")
    if info["weights"] is not None:
        lines.append(f"weights:         {_short(info['weights'])}")
    lines += [
        f"knots:           {len(info['knots'])} ({info['distinct_knots']} distinct)  {_short(info['knots'], '{:.10g}')}",
        f"domain:          [{info['domain'][0]:.10g}, {info['domain'][1]:.10g}]",
        f"closed:          {'yes' if info['closed'] else 'no'}",
        f"length:          {info['length_mm']:.6f} mm ({info['length_source']})",
    ]
    if info["tool_axis_length_mm"] is not None:
        lines.append(f"tool axis H:     {info['tool_axis_length_mm']:.6g} mm")
    if info["fit_report"] is not None:
        summary = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}"
                            for k, v in info["fit_report"].items())
        lines.append(f"fit report:      {summary or '(no scalar entries)'}")
    lines.append(f"feed correction: {'present' if info['feed_correction'] else 'none'}")
    if "spans" in info:
        lines.append(f"knot spans (arc length eps {info['spans_eps']:g}):")
        lines.append(f"  {'span':>4}  {'u_start':>14}  {'u_end':>14}  {'length mm':>14}  {'cumulative mm':>14}")
        for s in info["spans"]:
            lines.append(f"  {s['index']:>4}  {s['u_start']:>14.10g}  {s['u_end']:>14.10g}  "
                         f"{s['length_mm']:>14.4f}  {s['cumulative_mm']:>14.4f}")
    return "\n".join(lines) + "\n"


def summarize_program(document) -> dict:
    """The facts ``info`` prints about a program document, as a JSON-ready mapping."""
    program = document.program
    segments = []
    for i, s in enumerate(program.segments):
        start, end = s.end_points()
        segments.append({
            "index": i, "kind": s.kind, "motion": s.motion, "length_mm": s.length, "feed_mm_s": s.feed,
            "lines": [s.source_lines[0], s.source_lines[-1]] if s.source_lines else [], "tool": s.tool,
            "degree": s.spline.degree, "control_points": s.spline.tool_tip.n_control_points,
            "start": start.tolist(), "end": end.tolist(), "feed_correction": s.fcp is not None})
    junctions = [{"after": i, "kind": j.kind, "turn_deg": math.degrees(j.turn), "reason": j.reason}
                 for i, j in enumerate(program.junctions)]
    counts = {kind: sum(s.kind == kind for s in program.segments) for kind in ("line", "arc", "fitted", "rapid",
                                                                               "reorient")}
    return {"source": document.source, "segments_count": len(program), "length_mm": program.length,
            "kinds": counts, "stops": sum(j.kind == "stop" for j in program.junctions),
            "five_axis": program.segments[0].spline.has_orientation, "segments": segments, "junctions": junctions}


def format_program(info: dict) -> str:
    kinds = ", ".join(f"{n} {k}" for k, n in info["kinds"].items() if n)
    lines = [f"source:          {info['source'].get('id')}",
             f"program:         {info['segments_count']} segments ({kinds}), {info['stops']} stops, "
             f"{'5-axis' if info['five_axis'] else '3-axis'}",
             f"length:          {info['length_mm']:.6f} mm",
             f"  {'seg':>4}  {'kind':<8} {'motion':<6} {'length mm':>12} {'feed mm/s':>10} {'lines':>13} {'ctrl':>5}  "
             f"junction after"]
    for s, j in zip(info["segments"], info["junctions"] + [None]):
        feed = "-" if s["feed_mm_s"] is None else f"{s['feed_mm_s']:.4g}"
        span = "-" if not s["lines"] else (f"{s['lines'][0]}" if s["lines"][0] == s["lines"][1]
                                            else f"{s['lines'][0]}-{s['lines'][1]}")
        after = "" if j is None else (j["kind"] if j["kind"] != "stop" else f"stop: {j['reason']}")
        lines.append(f"  {s['index']:>4}  {s['kind']:<8} {s['motion']:<6} {s['length_mm']:>12.4f} {feed:>10} "
                     f"{span:>13} {s['control_points']:>5}  {after}")
    return "\n".join(lines) + "\n"


def run(args) -> int:
    import json
    import sys

    from nurbs_cnc.io.json_files import load_json, read_document
    from nurbs_cnc.io.program_document import PROGRAM_VERSION, ProgramDocument
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    data = read_document(args.file, "toolpath", lambda text: load_json(text, "toolpath document"))
    if isinstance(data, dict) and data.get("version") == PROGRAM_VERSION:
        info = summarize_program(read_document(args.file, "program", lambda _: ProgramDocument.from_dict(data)))
        text = format_program(info)
    else:
        info = summarize(read_document(args.file, "toolpath", lambda _: ToolpathDocument.from_dict(data)),
                         spans=args.spans)
        text = format_summary(info)
    sys.stdout.write(json.dumps(info, indent=2, allow_nan=False) + "\n" if args.json else text)
    return 0
