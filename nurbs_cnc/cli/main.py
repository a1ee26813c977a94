"""``nurbs-cnc`` entry point: discovers the subcommands in :mod:`nurbs_cnc.cli.commands`.

A subcommand module defines ``HELP`` (one line) and ``register(subparsers)``, which adds its
parser and sets ``func=handler``; the handler takes the parsed arguments and returns an exit
code (or None). Project errors print as one line ``nurbs-cnc CMD: error: ...`` and exit 2.

Start-up time: only the command being run builds its parser (the settings schema behind the
flags imports numpy and scipy); the others are listed by their ``HELP``, so ``nurbs-cnc
--help`` imports the command modules alone, which keep their heavy imports in functions.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from nurbs_cnc import __version__
from nurbs_cnc.cli import commands
from nurbs_cnc.core.errors import NurbsCncError


def _command_of(argv) -> str | None:
    """The subcommand named on the command line (the first word that is no option)."""
    for word in argv:
        if not word.startswith("-"):
            return word
    return None


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser; with ``argv``, only the command it names gets its full parser."""
    parser = argparse.ArgumentParser(
        prog="nurbs-cnc",
        description="NURBS toolpath CNC: fit, schedule, interpolate, simulate, run the ROS graph, bags.",
    )
    parser.add_argument("--version", action="version", version=f"nurbs-cnc {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    chosen = None if argv is None else _command_of(argv)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if argv is None or info.name == chosen:
            module.register(subparsers)
        else:
            subparsers.add_parser(info.name, help=module.HELP)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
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
