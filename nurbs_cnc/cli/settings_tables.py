"""The README's settings tables, generated from the settings schema (nurbs_cnc.core.settings).

    python -m nurbs_cnc.cli.settings_tables            # print the tables
    python -m nurbs_cnc.cli.settings_tables --write    # rewrite them in README.md

Each table sits in README.md between ``<!-- BEGIN generated: NAME -->`` and ``<!-- END
generated: NAME -->``; test/cli/test_settings_tables.py fails when the README and the schema
differ. No rclpy: the node lists are nurbs_cnc.ros.nodes.parameters and nurbs_cnc.ros.executables.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from nurbs_cnc.core.feed.limits import TS
from nurbs_cnc.core.fitting.options import CONSTRAINTS, FitOptions
from nurbs_cnc.core.settings import Setting, settings_of
from nurbs_cnc.pipeline.config import RUN_SETTINGS
from nurbs_cnc.ros.executables import EXECUTABLES
from nurbs_cnc.ros.nodes.parameters import NODE_PARAMETERS

__all__ = ["README", "TABLES", "check_readme", "render", "rewrite"]

README = Path(__file__).resolve().parents[2] / "README.md"
REGENERATE = "python -m nurbs_cnc.cli.settings_tables --write"
_BLOCK = re.compile(r"(<!-- BEGIN generated: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- END generated: (?P=name) -->)",
                    re.S)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def _accepted(setting: Setting) -> str:
    if setting.words is not None:
        text = " \\| ".join(f"`{w}`" for w in setting.words)
    elif setting.type is bool:
        text = "`true` \\| `false`"
    elif setting.choices is not None:
        text = " \\| ".join(f"`{c}`" for c in setting.choices)
    elif setting.type is str:
        text = "text" + (f", items joined by `{setting.separator}`" if setting.separator else "")
    else:
        text = setting.range_text().strip() or "any"
    if setting.unset is not None:
        shown = "''" if setting.unset == "" else f"{setting.unset!r}"
        text += f"; `{shown}` = unset"
    return text


def _default(setting: Setting) -> str:
    if setting.default is None and setting.words is None:
        return f"unset: {setting.unset_means}" if setting.unset_means else "unset"
    return f"`{setting.default_text()}`"


def _nodes(setting: Setting) -> str:
    return ", ".join(name for name, settings in NODE_PARAMETERS.items() if setting in settings) or "-"


def _table(settings, flags: bool = True) -> str:
    rows = [f"| {'setting (flag)' if flags else 'parameter'} | type | default | accepted | changes | nodes | what |",
            "|---|---|---|---|---|---|---|"]
    for s in settings:
        kind = ("str" if s.words is not None else s.type.__name__) + (f" [{s.unit}]" if s.unit else "")
        name = f"`{s.name}` (`{s.flag}`)" if flags else f"`{s.name}`"
        rows.append(f"| {name} | {kind} | {_cell(_default(s))} | {_accepted(s)} | "
                    f"{'live' if s.live else 'start-up'} | {_nodes(s)} | {_cell(s.help)} |")
    return "\n".join(rows)


def _command_defaults() -> str:
    rows = ["| command | setting | its default | why |", "|---|---|---|---|"]
    node_only = [s for settings in NODE_PARAMETERS.values() for s in settings if s not in RUN_SETTINGS]
    for s in dict.fromkeys((*RUN_SETTINGS, TS, *node_only)):
        for command, override in s.commands.items():
            value = "(see why)" if override.value is None else f"`{s.default_text(command)}`"
            rows.append(f"| `{command}` | `{s.name}` | {value} | {_cell(override.why)} |")
    return "\n".join(rows)


def _executables() -> str:
    shared = {s.name for s in RUN_SETTINGS} | {s.name for s in settings_of(FitOptions)} | {CONSTRAINTS.name}
    rows = ["| executable | node | run / fit settings | own parameters |", "|---|---|---|---|"]
    for e in EXECUTABLES:
        settings = NODE_PARAMETERS.get(e.name)
        if settings is None:
            rows.append(f"| `{e.name}` | {e.name} | - | see Bags |")
            continue
        node = f"{e.axis_prefix}_x ... (`-r __node:={e.axis_prefix}_x -p axis:=x`)" if e.axis_prefix else e.name
        fit = [s.name for s in settings if s.name in shared and s not in RUN_SETTINGS]
        run = [s.name for s in settings if s in RUN_SETTINGS]
        run_text = ", ".join(f"`{n}`" for n in run) + (", every fit setting" if fit else "")
        own = ", ".join(f"`{s.name}` ({s.default_text()})" for s in settings if s.name not in shared)
        rows.append(f"| `{e.name}` | {node} | {run_text} | {own} |")
    return "\n".join(rows)


def _node_own() -> str:
    shared = set(RUN_SETTINGS) | set(settings_of(FitOptions)) | {CONSTRAINTS}
    seen, own = set(), []
    for settings in NODE_PARAMETERS.values():
        for s in settings:
            if s not in shared and s.name not in seen:
                seen.add(s.name)
                own.append(s)
    return _table(own, flags=False)


TABLES = {
    "run-settings": lambda: _table(RUN_SETTINGS),
    "fit-settings": lambda: _table((*settings_of(FitOptions), CONSTRAINTS)),
    "node-parameters": _node_own,
    "command-defaults": _command_defaults,
    "executables": _executables,
}


def render(name: str) -> str:
    return TABLES[name]() + "\n"


def rewrite(text: str) -> str:
    """``text`` with every generated block replaced by the current table."""
    return _BLOCK.sub(lambda m: m.group(1) + render(m.group("name")) + m.group(4), text)


def check_readme(path: Path = README) -> list[str]:
    """Names of the generated blocks of ``path`` that differ from the schema (and missing ones)."""
    text = path.read_text(encoding="utf-8")
    found = {m.group("name"): m.group("body") for m in _BLOCK.finditer(text)}
    return [name for name in TABLES if found.get(name) != render(name)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m nurbs_cnc.cli.settings_tables", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--write", action="store_true", help=f"rewrite the tables in {README.name}")
    args = parser.parse_args(argv)
    if args.write:
        README.write_text(rewrite(README.read_text(encoding="utf-8")), encoding="utf-8")
        stale = check_readme()
        if stale:
            print(f"README.md lacks the blocks {', '.join(stale)}: add BEGIN/END generated markers", file=sys.stderr)
            return 1
        return 0
    for name in TABLES:
        print(f"<!-- BEGIN generated: {name} -->\n{render(name)}<!-- END generated: {name} -->\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
