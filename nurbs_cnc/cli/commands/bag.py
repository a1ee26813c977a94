"""``nurbs-cnc bag info|play|recover``: look into, replay and repair recorded bags.

Each verb is one entry of :data:`VERBS` (name -> (help, add_arguments, handler)); a new verb
(``bag report``) is one more entry. Heavy modules are imported inside the handlers.
"""
from __future__ import annotations

import argparse
import sys

HELP = "inspect, replay and repair recorded MCAP bags"


def _info_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag directory (or its .mcap file)")


def _info(args) -> int:
    from nurbs_cnc.bag.info import bag_info, format_info

    info = bag_info(args.bag)
    sys.stdout.write(format_info(info))
    return 0 if info.complete else 1


def _recover_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag directory (or its .mcap file) left by a killed recorder")
    parser.add_argument("-o", "--output", default=None,
                        help="write the recovered bag to this new directory and leave BAG as it "
                             "is (default: repair in place, keeping the damaged file as "
                             "NAME.mcap.damaged)")


def _recover(args) -> int:
    from nurbs_cnc.bag.recovery import recover

    report = recover(args.bag, output=args.output)
    print(report.summary())
    return 0


def _play_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag directory (or its .mcap file)")
    parser.add_argument("-r", "--rate", type=float, default=1.0,
                        help="playback speed factor (> 0; default 1: recorded timing)")
    parser.add_argument("-l", "--loop", action="store_true", help="play again from the start at the end")
    parser.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                        help="play only these topics (default: all)")
    parser.add_argument("--clock", nargs="?", type=float, const=100.0, default=None, metavar="HZ",
                        help="publish the bag's time on /clock at HZ (default 100 Hz when given); "
                             "a recorded /clock topic is then not replayed")
    parser.add_argument("--delay", type=float, default=0.0,
                        help="seconds to wait after creating the publishers, before playing (default: 0)")
    parser.add_argument("--wait-for-subscribers", type=float, default=None, metavar="TIMEOUT",
                        help="before playing, wait until every played topic has a subscriber "
                             "(at most TIMEOUT seconds; default: do not wait)")
    parser.add_argument("--start-paused", action="store_true",
                        help="start paused; resume with the set_paused / toggle_paused service")
    parser.add_argument("--qos-depth", type=int, default=1000,
                        help="history depth of the publishers (default 1000)")
    parser.add_argument("--node-name", default="bag_player", help="player node name (default bag_player)")


def _play(args) -> int:
    from nurbs_cnc.ros.bag_player import PlayOptions, play

    result = play(PlayOptions(
        bag=args.bag, rate=args.rate, loop=args.loop, topics=args.topics, clock_hz=args.clock,
        delay=args.delay, wait_for_subscribers=args.wait_for_subscribers,
        start_paused=args.start_paused, qos_depth=args.qos_depth, node_name=args.node_name))
    print(result.summary())
    return 0


def _report_arguments(parser: argparse.ArgumentParser) -> None:
    from nurbs_cnc.analysis.cli import add_arguments  # argparse only; the analysis loads in the handler

    add_arguments(parser)


def _report(args) -> int:
    from nurbs_cnc.analysis.cli import run

    return run(args)


#: verb -> (help, add_arguments, handler)
VERBS = {
    "info": ("describe a bag like `ros2 bag info` (exit 1 if it is incomplete)", _info_arguments, _info),
    "play": ("republish a bag's messages with the recorded timing and QoS", _play_arguments, _play),
    "recover": ("rewrite the complete chunks of a bag whose recorder was killed as a valid bag",
                _recover_arguments, _recover),
    "report": ("compute a recorded run's metrics, PNG plots and a one-page summary", _report_arguments, _report),
}


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bag", help=HELP,
        description="Inspect, replay and repair rosbag2-compatible MCAP bags. Record with "
                    "`python -m nurbs_cnc.ros.nodes.bag_recorder --ros-args -p output:=DIR -p all:=true`.")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for name, (text, add_arguments, handler) in VERBS.items():
        verb = verbs.add_parser(name, help=text, description=text)
        add_arguments(verb)
        verb.set_defaults(func=handler)
