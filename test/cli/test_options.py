"""Flags generated from the settings schema: one spelling (the ROS name with dashes), the old
spellings still accepted, every default in --help, and the same defaults in `schedule`,
`simulate`, `run` and the nodes."""
from __future__ import annotations

import argparse
import json

import pytest

from nurbs_cnc.cli.commands.run import parameters
from nurbs_cnc.cli.main import build_parser, main
from nurbs_cnc.core.feed import FeedLimits
from nurbs_cnc.core.fitting import FitOptions
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.core.settings import settings_of
from nurbs_cnc.examples import build
from nurbs_cnc.pipeline.config import RUN_SETTINGS, RunConfig
from nurbs_cnc.pipeline.params_file import run_config_from_params
from nurbs_cnc.pipeline.program import feed_limits
from nurbs_cnc.ros.nodes.parameters import NODE_PARAMETERS

COMMANDS = {"simulate": ["tp.json", "-o", "out"], "run": ["--program", "spiral"], "demo": [],
            "schedule": ["tp.json", "-o", "feed.json"], "fit": ["cl.csv", "-o", "tp.json"],
            "interpolate": ["tp.json"]}
# old spelling -> (new spelling, a value)
ALIASES = {"--vmax": ("--v-max", "150"), "--amax": ("--a-max", "900"), "--jmax": ("--j-max", "9000"),
           "--kstar": ("--k-star", "2"), "--settle": ("--settle-time", "0.4"), "--fcp-eps": ("--eps-mse", "1e-10"),
           "--constraint": ("--constraints", "point:0"), "--step": ("--curve-step", "0.2")}


def _parse(command, *extra):
    return build_parser([command]).parse_args([command, *COMMANDS[command], *extra])


def _options(command):
    parser = build_parser([command])
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    return sub


def test_every_old_spelling_still_sets_the_same_value():
    tried = set()
    for command in COMMANDS:
        known = {o for a in _options(command)._actions for o in a.option_strings}
        for old, (new, value) in ALIASES.items():
            if old not in known:
                continue
            assert new in known, (command, new)
            dest = next(a.dest for a in _options(command)._actions if new in a.option_strings)
            assert getattr(_parse(command, old, value), dest) == getattr(_parse(command, new, value), dest)
            tried.add(old)
    assert tried == set(ALIASES)                  # every alias is accepted somewhere


def test_help_shows_every_default_and_no_deprecated_spelling(capsys):
    for command in COMMANDS:
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        for old in ALIASES:
            assert old + " " not in text and old + "\n" not in text, (command, old)
        for action in _options(command)._actions:
            if action.help == argparse.SUPPRESS or action.nargs == 0 or not action.option_strings \
                    or action.required or isinstance(action, argparse._HelpAction):
                continue
            assert "default" in action.help, (command, action.option_strings)


def test_the_other_commands_show_their_defaults_too():
    for command in ("bag", "info", "example"):
        parsers = [_options(command)]
        for action in parsers[0]._actions:
            if isinstance(action, argparse._SubParsersAction):
                parsers += list(action.choices.values())
        for parser in parsers:
            if parser.formatter_class is argparse.ArgumentDefaultsHelpFormatter:
                continue                              # argparse appends every default itself
            for action in parser._actions:
                if action.help == argparse.SUPPRESS or action.nargs == 0 or not action.option_strings \
                        or action.required or isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                    continue
                assert "default" in action.help, (parser.prog, action.option_strings)


def test_one_spelling_the_ros_name_with_dashes():
    fit = {a.dest: a for a in _options("fit")._actions if a.help != argparse.SUPPRESS}
    for setting in settings_of(FitOptions):
        assert setting.flag in fit[setting.name].option_strings
    simulate = {a.dest: a for a in _options("simulate")._actions if a.help != argparse.SUPPRESS}
    for setting in RUN_SETTINGS:
        assert simulate[setting.name].option_strings[0] == "--" + setting.name.replace("_", "-")


def test_run_passes_the_flags_to_the_nodes_as_their_parameters():
    args = _parse("run", "--vmax", "200", "--chord-error", "none", "--feedforward", "--no-quantize")
    assert parameters(args) == {"v_max": 200.0, "chord_error": 0.0, "feedforward": "velocity_acceleration",
                                "quantize": False}
    assert parameters(_parse("run")) == {}


def test_schedule_simulate_run_and_the_nodes_have_the_same_defaults(tmp_path, capsys):
    """No flag, no params file: the same RunConfig in simulate, in every node (their declared
    parameter defaults) and from an empty params file; the same feed limits in `schedule`."""
    from nurbs_cnc.cli.commands.simulate import run_config

    reference = RunConfig()
    assert run_config(_parse("simulate")) == reference
    for node, settings in NODE_PARAMETERS.items():
        defaults = {s.name: s.external(s.default) for s in settings}
        config = RunConfig.from_parameters(defaults)
        for s in settings:
            if s in RUN_SETTINGS:
                assert getattr(config, s.name) == getattr(reference, s.name), (node, s.name)
    empty = tmp_path / "empty.yaml"
    empty.write_text("/**:\n  ros__parameters: {}\n")
    assert run_config_from_params(empty) == reference
    toolpath = tmp_path / "tp.json"
    build("extreme_knot").to_file(toolpath)
    for machine in ("xy_table", "five_axis_trt"):
        assert main(["schedule", str(toolpath), "-m", machine, "-o", str(tmp_path / "f.json"), "--json"]) == 0
        limits = json.loads(capsys.readouterr().out)["limits"]
        expected = feed_limits(load_machine(machine), RunConfig(machine=machine)).to_dict()
        assert limits == expected
        written = FeedLimits(**{**limits, "scales": tuple(limits["scales"])})
        assert written == FeedLimits.for_machine(load_machine(machine))


def test_a_flag_left_out_keeps_the_params_file_value_and_none_unsets_it(tmp_path):
    from nurbs_cnc.cli.commands.simulate import run_config

    params = tmp_path / "run.yaml"
    params.write_text("/**:\n  ros__parameters:\n    machine: xy_table\n    chord_error: 0.001\n    a_max: 1000\n")
    config = run_config(_parse("simulate", "--params-file", str(params), "--vmax", "120"))
    assert (config.machine, config.chord_error, config.a_max, config.v_max) == ("xy_table", 0.001, 1000.0, 120.0)
    config = run_config(_parse("simulate", "--params-file", str(params), "--chord-error", "none"))
    assert config.chord_error is None


def test_messages_name_the_spelling_the_user_typed(tmp_path, capsys):
    assert main(["interpolate", str(tmp_path / "x.json"), "--jmax", "-1"]) == 2
    assert "--jmax must be a finite number > 0" in capsys.readouterr().err
    assert main(["interpolate", str(tmp_path / "x.json"), "--j-max", "-1"]) == 2
    assert "--j-max must be a finite number > 0" in capsys.readouterr().err
