"""``nurbs-cnc fit PROGRAM -o doc.json``: a CL file's fitted toolpath, or an NC program's segments (Ch. 3).

A CSV CL file is one toolpath: the tolerance loop of Fig. 3.9 fits all its points and the
version-1 toolpath document is written. A G-code or APT/CLDATA program is read block by block
(nurbs_cnc.io.programs) and segmented (nurbs_cnc.core.program): rapids, corners, tool and
feed-mode changes split it; lines and arcs stay exact; runs of short CAM blocks are fitted with
the same options and checked against the programmed path between points. A program that is a
single fitted path is written as a version-1 document, any other as a version-2 program
document. Files are written atomically: bad input leaves no file. A tolerance given as ``none``
is not checked.
"""
from __future__ import annotations

import argparse
import re
import sys


def _tolerance(text: str):
    if text.strip().lower() in ("none", "off"):
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'none', got {text!r}") from None


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "fit", help="fit a CL file, or segment and fit an NC program (G-code, APT/CLDATA, CSV)",
        description="Fit a double-spline NURBS toolpath to CL data (thesis Ch. 3), or read, segment and fit a "
                    "whole NC program, and write the toolpath / program document.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("cl_file", metavar="PROGRAM", help="CSV CL points (x y z [i j k]), APT/CLDATA (.apt, .cls, "
                        "NX CLSF), G-code (.nc, .ngc, .tap; G0-G3, A C or I J K tool axes); the format is read from "
                        "the content")
    parser.add_argument("-o", "--output", metavar="FILE", required=True, help="toolpath document to write (JSON)")
    parser.add_argument("--format", choices=("csv", "apt", "gcode"), default=None,
                        help="CL format; None: from the extension or the content")
    parser.add_argument("--units", choices=("mm", "inch"), default=None,
                        help="units of a CSV file without a units comment")
    parser.add_argument("--machine", default="five_axis_trt", help="machine whose kinematics convert G-code A/C words")
    program = parser.add_argument_group("programs (G-code, APT)")
    program.add_argument("--tcp", action="store_true", help="tool-centre-point mode from the start (as after G43.4)")
    program.add_argument("--arc-radius-tolerance", type=float, default=0.01, metavar="MM",
                         help="largest start/end radius difference of an arc")
    program.add_argument("--corner-angle", type=float, default=30.0, metavar="DEG",
                         help="largest turn inside a fitted run; above it a vertex is a corner (the feed stops)")
    program.add_argument("--corner-tolerance", type=float, default=0.05, metavar="MM",
                         help="largest rounding of a vertex a fit may make, (l/2) tan(turn/4)")
    program.add_argument("--tangent-angle", type=float, default=0.1, metavar="DEG",
                         help="largest turn between segments the feed runs through without stopping")
    fit = parser.add_argument_group("fit (thesis Sec. 3.4)")
    fit.add_argument("--degree", type=int, default=3, help="spline degree p")
    fit.add_argument("--tol-position", type=_tolerance, default=0.02, metavar="MM",
                     help="largest point error e_max (Eq. 3.53), mm, or none")
    fit.add_argument("--tol-chord", type=_tolerance, default=0.005, metavar="Q",
                     help="chord-error sum (Eq. 3.55), or none")
    fit.add_argument("--tol-orientation", type=_tolerance, default=0.001, metavar="RAD",
                     help="largest orientation error (Eq. 3.54), rad, or none")
    fit.add_argument("--gamma", type=float, default=1.0, help="point-error weight (Eq. 3.66)")
    fit.add_argument("--beta", type=float, default=1.0e3, help="chord-error weight (Eq. 3.66)")
    fit.add_argument("--alpha", type=float, default=1.0e-8,
                     help="jerk weight (Eq. 3.66); scale-dependent: int |C_uuu|^2 du grows with the path length")
    fit.add_argument("--max-control-points", type=int, default=None, metavar="N",
                     help="cap on the control points; None: the number of points")
    fit.add_argument("--initial-control-points", type=int, default=None, metavar="N",
                     help="start count; None: floor((M+1)/20) + 1 (Sec. 3.4.1)")
    fit.add_argument("--insertions-per-iteration", type=int, default=None, metavar="N",
                     help="nodes added per pass; None: 1 below 100 control points, else up to 10%% of the count")
    fit.add_argument("--tool-axis-length", type=float, default=10.0, metavar="MM", help="H of Eq. 3.47")
    fit.add_argument("--closed", choices=("auto", "yes", "no"), default="auto",
                     help="closed path (C2 seam); auto: when the last point equals the first")
    fit.add_argument("--start-continuity", type=int, choices=(0, 1, 2), default=2,
                     help="derivatives fixed at the start (and the seam): Eq. 3.20-3.21")
    fit.add_argument("--duplicates", choices=("reject", "drop"), default="reject",
                     help="a point repeating its predecessor: reject the file or drop the point")
    fit.add_argument("--constraint", action="append", default=[], metavar="SPEC",
                     help="an extra equality constraint (repeatable; Eq. 3.42-3.43): point:K[:x,y,z], "
                          "tangent:K:dx,dy,dz or derivative:K:R:x,y,z at data point K (negative: from the end)")
    fit.add_argument("--end-tangent", action="store_true",
                     help="open paths: fix C'(u_m) too, estimated from the last points as the start's "
                          "derivatives are (Eq. 3.20-3.21)")
    out = parser.add_argument_group("output")
    out.add_argument("--arc-eps", type=float, default=1e-12, help="tolerance of the arc-length table (Eq. 3.59)")
    out.add_argument("--fcp-eps", type=_tolerance, default=1e-12, metavar="EPS",
                     help="mean-square tolerance of the feed-correction polynomial (Eq. 4.17) stored in the "
                          "document, or none")
    out.add_argument("--keep-best", action="store_true",
                     help="write the best fit even when the tolerances were not met (exit code 1)")
    out.add_argument("--json", action="store_true", help="print the fit report as JSON on stdout")
    verbosity = out.add_mutually_exclusive_group()
    verbosity.add_argument("--progress", action="store_true", help="print every pass of the loop on stderr")
    verbosity.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    parser.set_defaults(func=run)


def _with_line(error, cl) -> str:
    """The message, with the file line of the first 'point k' it names."""
    text = str(error)
    match = re.search(r"\bpoint (\d+)\b", text)
    if match and cl.lines is not None:
        k = int(match.group(1))
        if 0 <= k < cl.n_points:
            return f"{cl.source_id}:{cl.line_of(k)}: {text}"
    return f"{cl.source_id}: {text}"


def _summary(report) -> str:
    parts = [f"{report.status}: {report.control_points} control points (from {report.initial_control_points}, "
             f"{report.iterations} node insertions)",
             f"max / mean point error {report.max_error:.6g} / {report.mean_error:.6g} mm",
             f"chord-error sum {report.chord_error_sum:.6g}"]
    if report.max_orientation_error is not None:
        parts.append(f"max orientation error {report.max_orientation_error * 1e3:.6g} mrad")
    parts.append(f"length {report.length:.6f} mm, {report.elapsed_s:.3g} s")
    return ", ".join(parts)


def _fit_options(args):
    from nurbs_cnc.core.errors import InputError
    from nurbs_cnc.core.fitting import FitOptions
    from nurbs_cnc.io.constraint_spec import parse_constraints

    closed = {"auto": None, "yes": True, "no": False}[args.closed]
    try:
        return FitOptions(
            degree=args.degree, tol_position=args.tol_position, tol_chord=args.tol_chord,
            tol_orientation=args.tol_orientation, gamma=args.gamma, beta=args.beta, alpha=args.alpha,
            max_control_points=args.max_control_points, initial_control_points=args.initial_control_points,
            insertions_per_iteration=args.insertions_per_iteration, tool_axis_length=args.tool_axis_length,
            closed=closed, start_continuity=args.start_continuity, duplicates=args.duplicates,
            constraints=parse_constraints(args.constraint), end_tangent=args.end_tangent)
    except InputError as error:
        raise InputError(f"option: {error}") from None


def run(args) -> int:
    from nurbs_cnc.io.programs import detect_format, read_text

    options = _fit_options(args)
    fmt = args.format or detect_format(args.cl_file, read_text(args.cl_file))
    if fmt == "csv":
        return _fit_cl(args, options)
    return _fit_program(args, options, fmt)


def _program_options(args, fit, fmt):
    from nurbs_cnc.core.errors import InputError
    from nurbs_cnc.core.program import SegmentOptions
    from nurbs_cnc.io.programs import ReaderOptions
    from nurbs_cnc.pipeline.part_program import ProgramOptions

    try:
        return ProgramOptions(
            reader=ReaderOptions(machine=args.machine, units=args.units, arc_radius_tolerance=args.arc_radius_tolerance,
                                 tcp=args.tcp),
            segment=SegmentOptions(corner_angle=args.corner_angle, corner_tolerance=args.corner_tolerance,
                                   tangent_angle=args.tangent_angle, arc_eps=args.arc_eps),
            fit=fit, fcp_eps=args.fcp_eps, format=fmt)
    except InputError as error:
        raise InputError(f"option: {error}") from None


def _program_summary(built) -> str:
    counts = built.counts
    kinds = ", ".join(f"{counts[k]} {name}" for k, name in (("line", "lines"), ("arc", "arcs"), ("fitted", "fitted"),
                                                              ("rapid", "rapids"), ("reorient", "reorientations"))
                      if counts.get(k))
    return (f"{counts['blocks']} blocks -> {len(built.program)} segments ({kinds}), {counts['stops']} stops, "
            f"{built.program.length:.3f} mm")


def _fit_program(args, fit, fmt) -> int:
    import json

    from nurbs_cnc.core.errors import InputError

    if fit.constraints:
        raise InputError("option: --constraint names data points of one CL path; it does not apply to a "
                         f"{fmt} program (whose runs are fitted one by one)")
    from nurbs_cnc.io.program_document import ProgramDocument
    from nurbs_cnc.io.toolpath_document import ToolpathDocument
    from nurbs_cnc.pipeline.part_program import build_program

    built = build_program(args.cl_file, _program_options(args, fit, fmt))
    program = built.program
    if not args.quiet:
        for warning in built.warnings:
            print(f"warning: {warning}", file=sys.stderr)
    if len(program) == 1 and program.segments[0].kind == "fitted":
        segment = program.segments[0]
        document = ToolpathDocument.from_spline(
            segment.spline, source={"id": str(args.cl_file), "generator": "nurbs_cnc.fit"}, arc_length=segment.table,
            tool_axis_length=segment.tool_axis_length, fit_report=segment.fit_report,
            feed_correction=None if segment.fcp is None else segment.fcp.to_dict())
    else:
        document = ProgramDocument.from_program(program, source={"id": str(args.cl_file), "generator": "nurbs_cnc.fit"},
                                                extra={"warnings": list(built.warnings), "status": built.status})
    if args.json:
        report = {"status": built.status, "counts": built.counts, "warnings": list(built.warnings),
                  "timings_s": built.timings,
                  "segments": [{"kind": s.kind, "motion": s.motion, "length_mm": s.length, "feed_mm_s": s.feed,
                                "lines": [s.source_lines[0], s.source_lines[-1]] if s.source_lines else []}
                               for s in program.segments]}
        sys.stdout.write(json.dumps(report, indent=2, allow_nan=False) + "\n")
    document.to_file(args.output)
    if not args.quiet:
        print(f"{_program_summary(built)}; wrote {args.output}", file=sys.stderr)
    return 0


def _fit_cl(args, options) -> int:
    import json

    from nurbs_cnc.core.errors import ConvergenceError, InputError
    from nurbs_cnc.core.fitting import fit_toolpath
    from nurbs_cnc.io import toolpath_document
    from nurbs_cnc.io.cl_files import read_cl

    cl = read_cl(args.cl_file, "csv", units=args.units, machine=args.machine)
    show = args.progress or (not args.quiet and sys.stderr.isatty())

    def progress(record):
        if show:
            ori = ("" if record.max_orientation_error is None
                   else f", orientation {record.max_orientation_error:.4g} rad")
            chord = "" if record.chord_error_sum is None else f", chord sum {record.chord_error_sum:.4g}"
            print(f"pass {record.iteration}: {record.control_points} control points, max error "
                  f"{record.max_error:.4g} mm{chord}{ori}"
                  + (f" -> +{len(record.inserted)} node(s) ({record.reason})" if record.inserted else ""),
                  file=sys.stderr, flush=True)

    try:
        result = fit_toolpath(cl, options, progress=progress)
    except InputError as error:
        raise InputError(_with_line(error, cl)) from None
    if args.json:
        sys.stdout.write(json.dumps(result.report.to_dict(), indent=2, allow_nan=False) + "\n")
    if not result.ok and not args.keep_best:
        raise ConvergenceError(f"{args.cl_file}: {result.report.message}; no toolpath written "
                               f"(--keep-best writes the best fit)", best=result)
    document = toolpath_document.from_fit(result, arc_eps=args.arc_eps, fcp_eps=args.fcp_eps)
    document.to_file(args.output)
    if not args.quiet:
        print(f"{_summary(result.report)}; wrote {args.output}", file=sys.stderr)
    return 0 if result.ok else 1
