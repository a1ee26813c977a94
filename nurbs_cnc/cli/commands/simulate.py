"""``nurbs-cnc simulate``: the offline closed-loop run (no ROS): toolpath -> feed schedule ->
FCP interpolation -> IK -> per-axis servo loops against the drive plants -> FK, written as
time series (npz) and a metrics summary (json)."""
from __future__ import annotations

import argparse
import json
import sys

FEEDFORWARD = ("none", "velocity", "acceleration", "velocity_acceleration")


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Run settings shared by simulate / run / demo; unset ones come from --params-file or defaults."""
    parser.add_argument("--machine", default=None, help="machine name (config/machines) or YAML path")
    parser.add_argument("--params-file", default=None, help="ROS 2 params YAML whose '/**' section sets the run")
    parser.add_argument("--controller", default=None,
                        help="pid | lead_lag | loop_shaping | pole_placement | sliding_mode (default: machine's)")
    parser.add_argument("--feedforward", nargs="?", const="velocity_acceleration", default=None, choices=FEEDFORWARD,
                        help="inverse-plant feedforward (flag alone: velocity_acceleration)")
    parser.add_argument("--branch", default=None, choices=("auto", "positive", "negative"),
                        help="A/C inverse-kinematics branch (default auto)")
    parser.add_argument("--settle", type=float, default=None, dest="settle_time",
                        help="seconds the end pose is held after the profile (default 0.2)")
    parser.add_argument("--vmax", type=float, default=None, dest="v_max", help="feed limit [mm/s]")
    parser.add_argument("--amax", type=float, default=None, dest="a_max", help="tangential acceleration [mm/s^2]")
    parser.add_argument("--jmax", type=float, default=None, dest="j_max", help="tangential jerk [mm/s^3]")
    parser.add_argument("--chord-error", type=float, default=None, dest="chord_error", help="chord error [mm]")
    parser.add_argument("--kstar", type=float, default=None, dest="k_star", help="curvature rule k* [1/mm]")
    parser.add_argument("--profile", default=None, choices=("limited-jerk", "smooth"), help="transition shape")
    parser.add_argument("--thesis-curve", action="store_true", default=None, dest="thesis_curve",
                        help="schedule against the thesis' constraint curve alone (transitions at A_max, J_max)")
    parser.add_argument("--eps-mse", type=float, default=None, dest="eps_mse",
                        help="FCP tolerance when the toolpath has none (default 1e-12)")


def run_config(args):
    from nurbs_cnc.pipeline.config import RunConfig
    from nurbs_cnc.pipeline.params_file import run_config_from_params

    fields = ("machine", "controller", "feedforward", "branch", "settle_time", "v_max", "a_max", "j_max",
              "chord_error", "k_star", "profile", "thesis_curve", "eps_mse")
    overrides = {f: getattr(args, f, None) for f in fields}
    if getattr(args, "params_file", None):
        return run_config_from_params(args.params_file, **overrides)
    return RunConfig(**{k: v for k, v in overrides.items() if v is not None})


def register(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="offline closed-loop run (no ROS): time series + metrics",
                                   description=__doc__)
    parser.add_argument("toolpath", help="toolpath JSON document, built-in example name, or CL file")
    add_run_arguments(parser)
    parser.add_argument("-o", "--output", required=True, help="directory for timeseries.npz and metrics.json")
    parser.add_argument("--report", default=None, metavar="DIR",
                        help="also write the run report (metrics, plots, summary.md) here, as `bag report` does")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.set_defaults(func=_handler)


def _handler(args) -> int:
    from nurbs_cnc.pipeline import prepare_program, run_offline
    from nurbs_cnc.pipeline.inputs import load_toolpath

    config = run_config(args)
    toolpath = load_toolpath(args.toolpath)
    program = prepare_program(toolpath, config)
    result = run_offline(program, config)
    npz, summary = result.save(args.output)
    m = result.metrics
    if args.report:
        from nurbs_cnc.analysis.data import RunData
        from nurbs_cnc.analysis.report import write_report

        written = write_report(RunData.from_offline(result, program), args.report,
                               title=f"{toolpath.source.get('id')} (offline)")
        if not args.json:
            print(written.summary())
    if args.json:
        json.dump(m, sys.stdout, indent=2, default=str)
        sys.stdout.write("\n")
        return 0
    print(f"{toolpath.source.get('id')} on {config.machine}: {m['samples']} samples, "
          f"feed {m['feed']['duration_s']:.4f} s over {m['feed']['length_mm']:.3f} mm")
    for name, e in m["axis_tracking_error"].items():
        print(f"  axis {name}: max tracking error {e['max']:.6g} {e['unit']} (rms {e['rms']:.3g})")
    print(f"  tool tip tracking error max {m['tool_tip_tracking_error_um_max']:.3f} um; contour error max "
          f"{m['contour_error_mm_max'] * 1e3:.3f} um; orientation error max {m['orientation_error_rad_max']:.3g} rad")
    if "contour_error_eq_4_95_mm_max" in m:
        print(f"  contour error (Eq. 4.95) max {m['contour_error_eq_4_95_mm_max'] * 1e3:.3f} um")
    from nurbs_cnc.analysis.metrics import LIMIT_TOLERANCE_PCT

    over = [f"{a}.{kind} x{v[kind]['ratio']:.3f}" for a, v in m["limits_actual"].items()
            for kind in ("velocity", "acceleration", "jerk") if v[kind]["ratio"] > 1.0 + LIMIT_TOLERANCE_PCT / 100]
    over += [f"{a}.stroke ({v['stroke_samples_out']} samples out)" for a, v in m["limits_actual"].items()
             if v.get("stroke_samples_out")]
    print(f"  limit violations of the actual motion (more than {LIMIT_TOLERANCE_PCT:g} % over): "
          + (", ".join(over) if over else "none"))
    print(f"  final tool tip error {m['final_tool_tip_error_mm'] * 1e3:.3f} um")
    print(f"wrote {npz} and {summary}")
    return 0
