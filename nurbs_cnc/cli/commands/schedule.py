"""``nurbs-cnc schedule TOOLPATH --machine NAME -o FEED``: plan the feed profile of a toolpath.

Builds the constraint curve of the toolpath on the machine (drive velocity / acceleration / jerk,
curvature rule, chord error; thesis Sec. 4.4) and plans the multi-segment limited-jerk (or
jerk-continuous) profile under it (Sec. 4.5); writes the feed-profile document.
"""
from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "schedule", help="plan the feed profile of a toolpath on a machine",
        description="Plan the feed profile of a toolpath document on a machine and write the feed-profile "
                    "document. Unset tangential limits default to the slowest linear drive's velocity and "
                    "half its acceleration and jerk (the thesis' choice for the fan).")
    parser.add_argument("toolpath", metavar="TOOLPATH", help="toolpath document (JSON)")
    parser.add_argument("--machine", "-m", required=True, help="machine name (config/machines) or YAML path")
    parser.add_argument("-o", "--output", required=True, metavar="FEED", help="feed-profile document to write")
    parser.add_argument("--vmax", type=float, help="programmed feed V_max [mm/s] (default: slowest linear drive)")
    parser.add_argument("--amax", type=float,
                        help="tangential acceleration bound A_max [mm/s^2] (default: half the smallest linear limit)")
    parser.add_argument("--jmax", type=float,
                        help="tangential jerk bound J_max [mm/s^3] (default: half the smallest linear limit)")
    parser.add_argument("--chord-error", type=float, help="chord error tolerance ER [mm] (default: no chord limit)")
    parser.add_argument("--kstar", type=float,
                        help="curvature rule k* [1/mm]: feed halves at curvature k* (default: no curvature rule)")
    parser.add_argument("--ts", type=float, help="interpolation period [s] (default: the machine's sample time)")
    parser.add_argument("--profile", choices=("limited-jerk", "smooth"), default="limited-jerk",
                        help="transition shape: the thesis' limited jerk, or jerk-continuous (default: limited-jerk)")
    parser.add_argument("--thesis-curve", action="store_true",
                        help="use only the thesis' constraint curve (transitions always at A_max, J_max)")
    parser.add_argument("--step", type=float, default=0.1, help="constraint-curve grid step [mm] (default: 0.1)")
    parser.add_argument("--json", action="store_true", help="print the schedule summary as JSON")
    parser.set_defaults(func=run)


def default_limits(machine, args):
    """FeedLimits from the arguments; unset tangential limits from the slowest linear drive."""
    from nurbs_cnc.core.errors import InputError
    from nurbs_cnc.core.feed import DEFAULT_SCALES, FeedLimits

    linear = [axis for axis in machine.axes if axis.unit == "mm"]
    if not linear and None in (args.vmax, args.amax, args.jmax):
        raise InputError(f"machine {machine.name!r} has no linear axis to default --vmax/--amax/--jmax from")
    vmax = args.vmax if args.vmax is not None else min(a.velocity for a in linear)
    amax = args.amax if args.amax is not None else 0.5 * min(a.acceleration for a in linear)
    jmax = args.jmax if args.jmax is not None else 0.5 * min(a.jerk for a in linear)
    return FeedLimits(V_max=vmax, A_max=amax, J_max=jmax, chord_error=args.chord_error,
                      Ts=args.ts if args.ts is not None else machine.sample_time, k_star=args.kstar,
                      scales=(1.0,) if args.thesis_curve else DEFAULT_SCALES)


def run(args) -> int:
    import json

    from nurbs_cnc.core.feed.schedule import schedule_toolpath
    from nurbs_cnc.core.machine import load_machine
    from nurbs_cnc.io.feed_document import FeedDocument
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    document = ToolpathDocument.from_file(args.toolpath)
    machine = load_machine(args.machine)
    limits = default_limits(machine, args)
    result = schedule_toolpath(document.spline(), document.arc_length, machine, limits, profile=args.profile,
                               step=args.step)
    source = {"id": str(document.source.get("id", "unnamed")), "toolpath": str(args.toolpath),
              "machine": machine.name}
    FeedDocument.from_result(result, limits, source).to_file(args.output)
    summary = result.summary()
    if args.json:
        print(json.dumps({"output": str(args.output), "limits": limits.to_dict(), **summary}, indent=2))
        return 0
    constraints = summary["constraints"]
    active = ", ".join(f"{name} {share:.0%}" for name, share in constraints["active_share"].items() if share > 0)
    print(f"feed profile    {args.output}  ({summary['shape']}, status {summary['status']})")
    print(f"toolpath        {args.toolpath} on {machine.name}: {summary['length']:.4f} mm")
    print(f"limits          V_max {limits.V_max:g} mm/s, A_max {limits.A_max:g} mm/s^2, J_max {limits.J_max:g} mm/s^3"
          + (f", ER {limits.chord_error:g} mm" if limits.chord_error else "")
          + (f", k* {limits.k_star:g} 1/mm" if limits.k_star else ""))
    print(f"cycle time      {summary['duration']:.4f} s  (max feed {summary['max_feed']:.2f} mm/s, "
          f"{summary['plateaus']} plateaus, {summary['transitions']} transitions)")
    print(f"constraints     {active} (thesis curve, Fig. 4.16); cruise limit "
          f"{constraints['min_cruise_feed']:.3g}..{constraints['max_cruise_feed']:.3g} mm/s")
    if summary["status"] != "ok":
        print(f"note            {summary['message']}")
    print(f"compute time    {summary['compute_time_s']:.3f} s")
    return 0
