"""``nurbs-cnc interpolate FILE --method M [--eps-mse E --feed V --amax A --jmax J --ts T] [--json]``.

Interpolates a toolpath document along a constant-feed, limited-jerk displacement profile (the
set-up of thesis Table 4.1: 50 mm/s, A = 4905 mm/s^2, J = 5e4 mm/s^3, Ts = 1 ms) and prints the
feed fluctuation of Eq. 4.93-4.94 and the per-step cost of the method. ``--method all`` compares
every method. For ``fcp`` the document's feed_correction section is used unless ``--eps-mse`` asks
for a new fit (without either it is fitted at 1e-12).
"""
from __future__ import annotations

import argparse
import json
import math

from nurbs_cnc.core.machine import DEFAULT_SAMPLE_TIME

METHOD_CHOICES = ("natural", "taylor1", "taylor2", "taylor-knots", "fcp", "all")
DEFAULT_EPS_MSE = 1e-12


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "interpolate", help="interpolate a toolpath: feed fluctuation (Eq. 4.93-4.94) and per-step cost",
        description="Interpolate a toolpath document along a constant-feed limited-jerk profile and report "
                    "the feed fluctuation (thesis Eq. 4.93-4.94) and the per-step cost of the method.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("file", metavar="FILE", help="toolpath document (JSON) with its arc-length table")
    parser.add_argument("--method", choices=METHOD_CHOICES, default="fcp",
                        help="natural (Eq. 4.3), taylor1/taylor2 (Eq. 4.6/4.8), taylor-knots (Lei et al.), "
                             "fcp (feed correction polynomial), or all")
    parser.add_argument("--eps-mse", type=float, default=None,
                        help=f"fit the feed correction polynomial with this MSE tolerance (Eq. 4.17) instead of "
                             f"using the document's; default {DEFAULT_EPS_MSE:g} when the document has none")
    parser.add_argument("--feed", type=float, default=50.0, help="commanded feed, mm/s")
    parser.add_argument("--amax", type=float, default=4905.0, help="tangential acceleration limit, mm/s^2")
    parser.add_argument("--jmax", type=float, default=5.0e4, help="tangential jerk limit, mm/s^3")
    parser.add_argument("--ts", type=float, default=DEFAULT_SAMPLE_TIME, help="interpolation period Ts, s")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.set_defaults(func=run)


def _positive(value: float, flag: str, unit: str) -> float:
    from nurbs_cnc.core.errors import InputError

    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{flag} must be a finite number > 0 {unit}, got {value!r}")
    return value


def _per_step_time(stepper, s) -> float:
    """Mean wall time of one ``stepper.step`` over the sequence (the node's per-tick cost), s."""
    import time

    values = s.tolist()
    step = stepper.step
    started = time.perf_counter()
    for x in values:
        step(x)
    return (time.perf_counter() - started) / len(values)


def evaluate(document, methods, *, eps_mse=None, feed=50.0, amax=4905.0, jmax=5.0e4, Ts=DEFAULT_SAMPLE_TIME) -> dict:
    """The report ``interpolate`` prints, as a JSON-ready mapping."""
    import time

    from nurbs_cnc.core.errors import InputError
    from nurbs_cnc.core.feed.constraints import ConstraintCurve
    from nurbs_cnc.core.feed.planner import FeedScheduler
    from nurbs_cnc.core.interpolation import FeedCorrectionPolynomial, Interpolator, fit_feed_correction

    for value, flag, unit in ((feed, "--feed", "mm/s"), (amax, "--amax", "mm/s^2"), (jmax, "--jmax", "mm/s^3"),
                              (Ts, "--ts", "s")):
        _positive(value, flag, unit)
    if eps_mse is not None:
        _positive(eps_mse, "--eps-mse", "(Eq. 4.17, [u]^2)")
    table = document.arc_length
    if table is None:
        raise InputError("the toolpath document has no arc_length table (u_i, s_i): the interpolators need it "
                         "(add it with ToolpathDocument.with_arc_length(eps), e.g. eps = 1e-12)")
    spline = document.spline()
    S = table.length
    plan = FeedScheduler().plan(ConstraintCurve.from_feed([0.0, S], [feed, feed], amax, jmax, Ts=Ts))
    _, s = plan.profile.sample(Ts)
    fcp, fcp_source = None, None
    if "fcp" in methods:
        if eps_mse is None and document.feed_correction is not None:
            fcp, fcp_source = FeedCorrectionPolynomial.from_dict(document.feed_correction), "document"
        else:
            eps = DEFAULT_EPS_MSE if eps_mse is None else eps_mse
            started = time.perf_counter()
            fcp = fit_feed_correction(spline.tool_tip, table, eps)
            fcp_source = f"fitted here in {time.perf_counter() - started:.3g} s"
    rows = []
    for method in methods:
        interpolator = Interpolator(spline, table, method, fcp=fcp if method == "fcp" else None)
        result = interpolator.interpolate(s)
        stats = result.fluctuation(Ts, reference_feed=feed)
        row = {
            "method": method,
            "status": result.status.value,
            "max_percent": stats.max_percent,
            "mean_percent": stats.mean_percent,
            "worst_sample": stats.worst_sample,
            "per_step_us": 1e6 * _per_step_time(interpolator.stepper(), s),
            "vectorized_ns_per_sample": 1e9 * result.time_per_sample if method in ("natural", "fcp") else None,
            "end_gap_u": result.end_gap,
            "clamped_steps": result.clamped_steps,
        }
        if method == "fcp":
            row.update(segments=fcp.n_segments, eps_mse=fcp.eps_mse, fcp_source=fcp_source)
        rows.append(row)
    return {
        "source": document.source,
        "length_mm": S,
        "samples": int(s.size),
        "duration_s": plan.profile.duration,
        "Ts_s": Ts,
        "feed_mm_s": feed,
        "A_max_mm_s2": amax,
        "J_max_mm_s3": jmax,
        "results": rows,
    }


def run(args) -> int:
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    methods = ("natural", "taylor1", "taylor2", "taylor-knots", "fcp") if args.method == "all" else (args.method,)
    document = ToolpathDocument.from_file(args.file)
    report = evaluate(document, methods, eps_mse=args.eps_mse, feed=args.feed, amax=args.amax, jmax=args.jmax,
                      Ts=args.ts)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"toolpath {report['source'].get('id')!s}: S = {report['length_mm']:.6g} mm, {report['samples']} samples "
          f"of {1e3 * report['Ts_s']:g} ms ({report['duration_s']:.4g} s) at {report['feed_mm_s']:g} mm/s, "
          f"A = {report['A_max_mm_s2']:g} mm/s^2, J = {report['J_max_mm_s3']:g} mm/s^3")
    print(f"{'method':<13} {'max [%]':>11} {'mean [%]':>11} {'per step [us]':>14} {'vector [ns]':>12}  status")
    for row in report["results"]:
        vector = "-" if row["vectorized_ns_per_sample"] is None else f"{row['vectorized_ns_per_sample']:.1f}"
        note = (f"  {row['segments']} segments, eps_MSE {row['eps_mse']:g} ({row['fcp_source']})"
                if row["method"] == "fcp" else "")
        if row["status"] == "end_corrected":
            note += f"  (the last step closed a gap of {row['end_gap_u']:.3g} in u)"
        elif row["status"] == "clamped":
            note += f"  (held at u_m for the last {row['clamped_steps']} steps)"
        print(f"{row['method']:<13} {row['max_percent']:>11.4g} {row['mean_percent']:>11.4g} "
              f"{row['per_step_us']:>14.3g} {vector:>12}  {row['status']}{note}")
    return 0
