"""``nurbs-cnc`` entry point: discovers the subcommands in :mod:`nurbs_cnc.cli.commands`.

A subcommand module defines ``register(subparsers)``, which adds its parser and sets
``func=handler``; the handler takes the parsed arguments and returns an exit code (or None).
Project errors print as one line ``nurbs-cnc CMD: error: ...`` and exit 2.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from nurbs_cnc import __version__
from nurbs_cnc.cli import commands
from nurbs_cnc.core.errors import NurbsCncError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nurbs-cnc",
        description="NURBS toolpath CNC: fit, schedule, interpolate, simulate, run the ROS graph, bags.",
    )
    parser.add_argument("--version", action="version", version=f"nurbs-cnc {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands.__name__}.{info.name}").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except NurbsCncError as error:
        print(f"nurbs-cnc {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
