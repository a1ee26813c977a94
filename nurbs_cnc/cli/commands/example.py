"""``nurbs-cnc example NAME [-o FILE]`` / ``nurbs-cnc example --list``: write a built-in seed case.

A case is either a toolpath document (JSON, ready for ``info``, the scheduler, the interpolator)
or a CL file (data for the fitter). Without ``-o`` the case is printed to stdout.
"""
from __future__ import annotations

import argparse
import sys

HELP = "write a built-in seed case (toolpath document or CL file)"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "example", help=HELP,
        description="Write a built-in seed case: a toolpath document (JSON) or a CL file.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("name", nargs="?", help="case name (see --list)")
    parser.add_argument("-o", "--output", metavar="FILE", default=None,
                        help="write here (atomically) instead of stdout")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    parser.set_defaults(func=run)


def run(args) -> int:
    from nurbs_cnc import examples
    from nurbs_cnc.core.errors import InputError

    if args.list:
        cases = examples.available()
        width = max((len(name) for name in cases), default=0)
        for name, case in cases.items():
            print(f"{name:<{width}}  {case.description}")
        return 0
    if not args.name:
        raise InputError("give a case NAME (or --list); available: " + ", ".join(examples.available()))
    case = examples.build(args.name)
    if isinstance(case, str):
        text = case
        if args.output:
            from nurbs_cnc.io.json_files import write_text_atomic

            write_text_atomic(args.output, text)
    else:
        if args.output:
            case.to_file(args.output)
        text = case.to_json()
    if args.output:
        print(f"wrote {args.name} to {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0
