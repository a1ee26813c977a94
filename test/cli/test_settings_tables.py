"""The README's settings tables are the schema's: regenerate them with
``python -m nurbs_cnc.cli.settings_tables --write`` after changing a declaration."""
from __future__ import annotations

from nurbs_cnc.cli import settings_tables
from nurbs_cnc.core.fitting import FitOptions
from nurbs_cnc.core.settings import settings_of
from nurbs_cnc.pipeline.config import RUN_SETTINGS
from nurbs_cnc.ros.executables import EXECUTABLES


def test_the_readme_tables_equal_the_generated_ones():
    stale = settings_tables.check_readme()
    assert not stale, (f"README.md's generated tables {stale} differ from the settings schema; regenerate them "
                       f"with `{settings_tables.REGENERATE}`")


def test_every_setting_and_executable_has_its_row():
    run, fit = settings_tables.render("run-settings"), settings_tables.render("fit-settings")
    for setting in RUN_SETTINGS:
        assert f"| `{setting.name}` (`{setting.flag}`) |" in run
    for setting in settings_of(FitOptions):
        assert f"| `{setting.name}` (`{setting.flag}`) |" in fit
    executables = settings_tables.render("executables")
    assert all(f"| `{e.name}` |" in executables for e in EXECUTABLES)


def test_rewrite_replaces_only_the_marked_blocks():
    text = "intro\n<!-- BEGIN generated: command-defaults -->\nold\n<!-- END generated: command-defaults -->\nend\n"
    out = settings_tables.rewrite(text)
    assert out.startswith("intro\n") and out.endswith("<!-- END generated: command-defaults -->\nend\n")
    assert "old" not in out and "| `interpolate` | `a_max` | `4905 mm/s^2` |" in out
