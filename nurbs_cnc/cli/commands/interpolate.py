"""``nurbs-cnc interpolate FILE --method M [--eps-mse E --feed V --a-max A --j-max J --ts T] [--json]``.

Prints the interpolation study of thesis Table 4.1 (nurbs_cnc.analysis.interpolation_study):
the feed fluctuation of Eq. 4.93-4.94 and the per-step cost of each method along a constant-feed,
limited-jerk profile (50 mm/s, A = 4905 mm/s^2, J = 5e4 mm/s^3, Ts = 1 ms: the schema's
defaults of this command). ``--method all`` compares every method. For ``fcp`` the document's
feed_correction section is used unless ``--eps-mse`` asks for a new fit (without either it is
fitted at 1e-12).
"""
from __future__ import annotations

# Start-up time: `nurbs-cnc --help` imports every command module (nurbs_cnc.cli.main), so the
# heavy modules (numpy, scipy, the settings schema behind the flags) are imported in functions.

import json
import math

HELP = "interpolate a toolpath: feed fluctuation (Eq. 4.93-4.94) and per-step cost"
METHOD_CHOICES = ("natural", "taylor1", "taylor2", "taylor-knots", "fcp", "all")
FEED_DEFAULT = 50.0             # mm/s, Table 4.1's commanded feed


def _settings():
    """The run settings this command takes (their interpolate defaults: the Table 4.1 set-up)."""
    from nurbs_cnc.core.feed.limits import A_MAX, J_MAX, TS
    from nurbs_cnc.pipeline.config import EPS_MSE

    return A_MAX, J_MAX, TS, EPS_MSE


def register(subparsers) -> None:
    from nurbs_cnc.cli.options import add_settings

    parser = subparsers.add_parser(
        "interpolate", help=HELP,
        description="Interpolate a toolpath document along a constant-feed limited-jerk profile and report "
                    "the feed fluctuation (thesis Eq. 4.93-4.94) and the per-step cost of the method.")
    parser.add_argument("file", metavar="FILE", help="toolpath document (JSON) with its arc-length table")
    parser.add_argument("--method", choices=METHOD_CHOICES, default="fcp",
                        help="natural (Eq. 4.3), taylor1/taylor2 (Eq. 4.6/4.8), taylor-knots (Lei et al.), "
                             "fcp (feed correction polynomial), or all (default: fcp)")
    parser.add_argument("--feed", type=float, default=FEED_DEFAULT,
                        help=f"commanded feed [mm/s] (default: {FEED_DEFAULT:g}, Table 4.1)")
    add_settings(parser, _settings(), command="interpolate")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.set_defaults(func=run)


def _positive(value: float, flag: str, unit: str) -> float:
    from nurbs_cnc.core.errors import InputError

    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{flag} must be a finite number > 0 {unit}, got {value!r}")
    return value


def run(args) -> int:
    from nurbs_cnc.analysis.interpolation_study import METHODS, interpolation_study
    from nurbs_cnc.cli.options import spelled, values
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    a_max, j_max, ts, eps_mse = settings = _settings()
    given = {s.name: s.default for s in settings} | values(args, settings, "interpolate")
    _positive(args.feed, "--feed", "mm/s")
    for setting in (a_max, j_max, ts):
        _positive(given[setting.name], spelled(args, setting), setting.unit)
    if given["eps_mse"] is not None:
        _positive(given["eps_mse"], spelled(args, eps_mse), "(Eq. 4.17, [u]^2)")
    methods = METHODS if args.method == "all" else (args.method,)
    document = ToolpathDocument.from_file(args.file)
    report = interpolation_study(document, methods, eps_mse=given["eps_mse"], feed=args.feed, amax=given["a_max"],
                                 jmax=given["j_max"], Ts=given["ts"])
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
