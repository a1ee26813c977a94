"""``nurbs-cnc bag report BAG -o DIR``: arguments and handler (registered by cli/commands/bag.py).

Only argparse at import time; the analysis modules are imported by the handler.
"""
from __future__ import annotations

import argparse

HELP = "compute a recorded run's metrics and write PNG plots and a one-page Markdown summary"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag directory (or its .mcap file); an unfinished bag is read up to its "
                                    "last complete chunk")
    parser.add_argument("-o", "--output", required=True, metavar="DIR",
                        help="report directory (created): summary.md, metrics.json, path/feed/axes/errors.png")
    parser.add_argument("-m", "--machine", default=None,
                        help="machine name (config/machines) or YAML path (default: the one the run names)")
    parser.add_argument("--namespace", default=None,
                        help="namespace of the run's topics, e.g. /cnc (default: found by topic names)")
    parser.add_argument("--no-plots", action="store_true",
                        help="write the summary and metrics only (no matplotlib needed)")
    parser.add_argument("--settle-tolerance", type=float, default=1e-3, metavar="MM",
                        help="band around the end point for the settling time [mm] (default 0.001)")
    parser.add_argument("--limit-tolerance", type=float, default=1.0, metavar="PCT",
                        help="how far over a drive limit the actual motion must go to count as a violation [%%] "
                             "(default 1: numerical derivatives of motion planned at a limit land a hair above it)")
    parser.add_argument("--cycle", type=int, default=None, metavar="N",
                        help="which cycle of a bag that recorded several cycle starts (`run --cycles`; default: "
                             "the last)")
    parser.add_argument("--json", action="store_true", help="print metrics.json instead of the short summary")


def run(args) -> int:
    from nurbs_cnc.analysis.report import ReportOptions, bag_report

    result = bag_report(ReportOptions(bag=args.bag, output=args.output, machine=args.machine,
                                      namespace=args.namespace, plots=not args.no_plots,
                                      settle_tolerance_mm=args.settle_tolerance,
                                      limit_tolerance_pct=args.limit_tolerance, cycle=args.cycle))
    print(result.metrics_path.read_text() if args.json else result.summary())
    return 0
