"""``nurbs-cnc example NAME [-o FILE]`` / ``nurbs-cnc example --list``: write a built-in seed case.

A case is either a toolpath document (JSON, ready for ``info``, the scheduler, the interpolator)
or a CL file (data for the fitter). Without ``-o`` the case is printed to stdout.
"""
from __future__ import annotations

import argparse
import sys


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "example", help="write a built-in seed case (toolpath document or CL file)",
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
            _write_text(args.output, text)
    else:
        if args.output:
            case.to_file(args.output)
        text = case.to_json()
    if args.output:
        print(f"wrote {args.name} to {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


def _write_text(path: str, text: str) -> None:
    import os
    import tempfile
    from pathlib import Path

    from nurbs_cnc.core.errors import InputError

    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"cannot write {path!r}: directory {str(directory)!r} does not exist")
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
