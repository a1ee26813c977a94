"""Command-line flags generated from the settings schema (nurbs_cnc.core.settings).

One spelling per setting, the ROS parameter name with dashes (``v_max`` -> ``--v-max``); the
spellings of earlier versions (``--vmax``, ``--kstar``, ``--settle``, ...) stay accepted as hidden
aliases so that scripts keep working. Every flag's help ends with its default: the command's own
where the schema declares one (CommandDefault, with the reason), else the setting's.

Flags default to "not given" so that a params file can fill what the command line leaves out;
:func:`given` returns the given values (internal form), :func:`values` adds the command's
defaults.

    add_settings(parser, RUN_SETTINGS, command="simulate")
    config = RunConfig(**values(args, RUN_SETTINGS, "simulate"))
"""
from __future__ import annotations

import argparse
from typing import Any, Iterable, Mapping

from nurbs_cnc.core.settings import Setting

__all__ = ["add_settings", "given", "help_text", "is_given", "spelled", "values"]

_SPELLED = "_spelled"            # namespace attribute: dest -> the option string the user typed


def help_text(setting: Setting, command: str | None = None, none_word: str = "") -> str:
    """The help line of ``setting``'s flag: what it does, its accepted values and its default."""
    parts = [setting.help]
    if setting.unit and setting.type is not bool:
        parts[0] += f" [{setting.unit}]"
    if setting.separator:
        parts.append(f"repeatable, or several joined by {setting.separator!r}")
    takes_none = bool(none_word) or _takes_none(setting)
    override = setting.commands.get(command) if command else None
    unset_default = setting.default_for(command) is None and setting.words is None
    if takes_none and not unset_default:
        parts.append(f"none: {none_word or setting.unset_means or 'unset'}")
    if setting.flag_alone is not None:
        parts.append(f"the flag alone: {setting.flag_alone}")
    if override is not None:
        parts.append(f"default: {override.why}" if override.value is None
                     else f"default: {setting.default_text(command)} ({override.why})")
    elif unset_default:
        parts.append(f"default{' (none)' if takes_none else ''}: {setting.unset_means or 'unset'}")
    else:
        parts.append(f"default: {setting.default_text(command)}")
    return "; ".join(parts).replace("%", "%%")          # argparse formats help with %


def _takes_none(setting: Setting) -> bool:
    """Numbers that may be unset take the word 'none' (a string's words are its own)."""
    return setting.optional and setting.words is None and setting.type is not str


class _Store(argparse.Action):
    """Stores the value and remembers which spelling was used (messages name the user's word)."""

    def __call__(self, parser, namespace, value, option_string=None):
        setting: Setting = self.const_setting
        if setting.separator:
            previous = getattr(namespace, self.dest, None)
            value = value if not previous else f"{previous}{setting.separator}{value}"
        setattr(namespace, self.dest, value)
        spellings = dict(getattr(namespace, _SPELLED, None) or {})
        spellings.setdefault(self.dest, option_string)
        setattr(namespace, _SPELLED, spellings)


def _converter(setting: Setting, none_word: bool):
    """Text -> internal value (argparse reports a bad number as 'invalid value')."""
    allow_none = none_word or _takes_none(setting)

    def convert(text: str):
        if allow_none and text.strip().lower() in ("none", "off"):
            return None
        if setting.words is not None:
            if text not in setting.words:
                raise argparse.ArgumentTypeError(f"expected one of {', '.join(setting.words)}, got {text!r}")
            return setting.words[text]
        if setting.type is int:
            try:
                return int(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if setting.type is float:
            try:
                return float(text)
            except ValueError:
                expected = "a number or 'none'" if allow_none else "a number"
                raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        return text

    convert.__name__ = setting.type.__name__
    return convert


def add_settings(parser, settings: Iterable[Setting], *, command: str, short: Mapping[str, str] | None = None,
                 none_word: Mapping[str, str] | None = None) -> None:
    """Add one flag per setting to ``parser`` (or an argument group) for ``command``.

    ``short``: setting name -> an extra visible short option (``-m``). ``none_word``: setting
    name -> what the word 'none' means for it in this command (fit: ``--eps-mse none`` stores
    no feed correction)."""
    none_word = none_word or {}
    for setting in settings:
        names = ([short[setting.name]] if short and setting.name in short else []) + [setting.flag]
        text = help_text(setting, command, none_word.get(setting.name, ""))
        if setting.type is bool:
            parser.add_argument(*names, dest=setting.name, action=argparse.BooleanOptionalAction, default=None,
                                help=text)
            for alias in setting.aliases:
                parser.add_argument(alias, dest=setting.name, action="store_true", default=None,
                                    help=argparse.SUPPRESS)
            continue
        common = dict(dest=setting.name, default=None, type=_converter(setting, setting.name in none_word),
                      action=_Store)
        if setting.choices:
            common["choices"] = setting.choices
        if setting.words is not None:
            common["metavar"] = "{" + ",".join(setting.words) + "}"
        if setting.flag_alone is not None:
            common["nargs"] = "?"
        action = parser.add_argument(*names, help=text, **common)
        action.const_setting = setting
        if setting.flag_alone is not None:
            action.const = setting.flag_alone
        for alias in setting.aliases:
            hidden = parser.add_argument(alias, help=argparse.SUPPRESS, **common)
            hidden.const_setting = setting
            if setting.flag_alone is not None:
                hidden.const = setting.flag_alone


def given(args, settings: Iterable[Setting]) -> dict[str, Any]:
    """{setting name: internal value} of the flags given on the command line ('none': None)."""
    return {s.name: getattr(args, s.name, None) for s in settings if is_given(args, s)}


def values(args, settings: Iterable[Setting], command: str) -> dict[str, Any]:
    """The given values, plus the command's own defaults (CommandDefault) for the others."""
    out = given(args, settings)
    for setting in settings:
        if setting.name not in out and command in setting.commands:
            out[setting.name] = setting.commands[command].value
    return out


def is_given(args, setting: Setting) -> bool:
    """Whether the flag was on the command line (also as 'none', which stores None)."""
    return setting.name in (getattr(args, _SPELLED, None) or {}) or getattr(args, setting.name, None) is not None


def spelled(args, setting: Setting) -> str:
    """The option string the user typed for ``setting`` (a deprecated alias too), else its flag."""
    return (getattr(args, _SPELLED, None) or {}).get(setting.name) or setting.flag
