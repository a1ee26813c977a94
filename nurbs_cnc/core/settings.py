"""Settings declared once: name, type, unit, default, range or choices, help, live or start-up only.

A setting lives in the metadata of the dataclass field that holds it::

    V_MAX = Setting("v_max", float, None, "feed limit V_max", unit="mm/s", low=0.0, low_open=True,
                    unset=0.0, unset_means="the slowest linear drive's velocity")

    @dataclass(frozen=True)
    class RunConfig:
        v_max: float | None = V_MAX.field()

and everything a user meets is generated from these declarations: the ROS parameter descriptors
(nurbs_cnc.ros.params), the command-line flags (nurbs_cnc.cli.options: ``--v-max``), the
params-file keys (nurbs_cnc.pipeline.params_file) and the README's settings tables
(nurbs_cnc.cli.settings_tables). Adding a setting is one declaration plus its use.

A value has two forms. The *internal* one is what the dataclass holds: None for an optional
setting left unset, True / False / None for a worded one such as ``closed``. The *external* one
is what ROS parameters and params files hold, which have no null: an optional setting declares
the value that stands for unset (``unset=0.0``: ``chord_error: 0.0`` is no chord limit), a worded
one its words (``words={"auto": None, "yes": True, "no": False}``).

Pure python: core imports nothing above it, and this module nothing but the error hierarchy.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any, Mapping

from nurbs_cnc.core.errors import InputError

__all__ = ["CommandDefault", "Setting", "check_fields", "field_names", "settings_of"]

METADATA_KEY = "nurbs_cnc.setting"
TYPES = (bool, int, float, str)


@dataclass(frozen=True)
class CommandDefault:
    """Another default for one command, and why it needs one (shown in --help and the README)."""

    value: Any
    why: str


@dataclass(frozen=True, eq=False)
class Setting:
    """One setting.

    name : the ROS parameter name and params-file key; the flag is ``--name-with-dashes``.
    type : bool, int, float or str (the external type; ints are accepted for floats).
    default : internal default (None: unset, see ``unset_means``).
    help : what it does, with the thesis equation where there is one.
    unit : e.g. 'mm/s'; '' for none.
    low, high : inclusive bounds of a number (``low_open``: low itself is excluded).
    choices : the accepted words of a str setting.
    live : True when a running node applies a new value (from its next request or run);
        False: start-up only (a read-only ROS parameter).
    unset : the external value standing for None (ROS parameters have no null); None: the
        setting cannot be unset.
    unset_means : what an unset value does.
    words : external word -> internal value (for settings whose internal values are not words).
    aliases : deprecated flag spellings, accepted and hidden from --help.
    commands : command name -> CommandDefault, where a command needs another default.
    flag_alone : value of the flag given without a value (None: the flag needs one).
    separator : a str setting holding a list: its items joined by this; the flag repeats.
    checked : the owning dataclass checks the value with :meth:`check`; False: its consumer
        does, which accepts more than the external form (a controller spec mapping).
    """

    name: str
    type: type
    default: Any
    help: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] | None = None
    live: bool = True
    unset: Any = None
    unset_means: str = ""
    words: Mapping[str, Any] | None = None
    aliases: tuple[str, ...] = ()
    commands: Mapping[str, CommandDefault] = dataclasses.field(default_factory=dict)
    flag_alone: Any = None
    separator: str | None = None
    checked: bool = True

    def __post_init__(self):
        if self.type not in TYPES:
            raise TypeError(f"setting {self.name}: type must be one of {TYPES}, got {self.type!r}")
        if self.unset is not None and not _is_type(self.unset, self.type):
            raise TypeError(f"setting {self.name}: unset {self.unset!r} is not a {self.type.__name__}")
        if self.default is not None or not self.optional:
            self.check(self.default)

    # -- what it is -------------------------------------------------------------------------
    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def optional(self) -> bool:
        """Whether None is a valid internal value."""
        return self.unset is not None or (self.words is not None and None in self.words.values())

    def field(self, required: bool = False, **kwargs):
        """The dataclass field holding this setting (``required``: no default)."""
        if required:
            return dataclasses.field(metadata={METADATA_KEY: self}, **kwargs)
        return dataclasses.field(default=self.default, metadata={METADATA_KEY: self}, **kwargs)

    def default_for(self, command: str | None = None) -> Any:
        """Internal default of ``command`` (its CommandDefault, else the setting's)."""
        override = self.commands.get(command) if command else None
        return override.value if override is not None else self.default

    # -- the two forms ----------------------------------------------------------------------
    def internal(self, value: Any) -> Any:
        """External (ROS, params file) -> internal value; a YAML null means unset."""
        if self.words is not None:
            if isinstance(value, str) and value in self.words:
                return self.words[value]
            return self.check(value)          # already internal (YAML reads yes / no as booleans)
        if value is None or (self.unset is not None and value == self.unset and _is_type(value, self.type)):
            return None
        return value

    def external(self, value: Any) -> Any:
        """Internal -> external value (None -> the unset value)."""
        if self.words is not None:
            for word, internal in self.words.items():
                if internal is value or (internal == value and type(internal) is type(value)):
                    return word
            raise InputError(f"{self.name} must be {self.requirement()}, got {value!r}")
        if value is None:
            if self.unset is None:
                raise InputError(f"{self.name} cannot be unset")
            return self.unset
        return float(value) if self.type is float else value

    # -- checks -----------------------------------------------------------------------------
    def check(self, value: Any) -> Any:
        """The internal ``value``, normalized (ints -> float for a float setting), or InputError
        naming the setting, the accepted range and unit, and the value."""
        if value is None and self.optional:
            return None
        if self.words is not None:
            if any(value is v or (v == value and type(v) is type(value)) for v in self.words.values()):
                return value
            raise InputError(f"{self.name} must be {self.requirement()}, got {value!r}")
        if not _is_type(value, self.type) or (self.type is float and not math.isfinite(value)):
            raise InputError(f"{self.name} must be {self.requirement()}, got {value!r}")
        if self.type in (int, float) and not self._in_range(value):
            raise InputError(f"{self.name} must be {self.requirement()}, got {value!r}")
        if self.choices is not None and value not in self.choices:
            raise InputError(f"{self.name} must be {self.requirement()}, got {value!r}")
        return float(value) if self.type is float else value

    def check_external(self, value: Any) -> Any:
        """The internal value of an external one, checked."""
        if self.words is None and self.type is float and _is_type(value, int):
            value = float(value)
        return self.check(self.internal(value))

    def _in_range(self, value) -> bool:
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return self.high is None or value <= self.high

    def requirement(self) -> str:
        """What an accepted value is, e.g. 'a finite number > 0 [mm/s]'."""
        unit = f" [{self.unit}]" if self.unit else ""
        if self.words is not None:
            return "one of " + ", ".join(self.words)
        if self.type is bool:
            return "true or false"
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        if self.type is str:
            return "a string"
        kind = "an integer" if self.type is int else "a finite number"
        return f"{kind}{self.range_text()}{unit}"

    def range_text(self) -> str:
        """' > 0', ' in [1, 9]', ' >= 4' or ''."""
        low, high = self.low, self.high
        if low is not None and high is not None:
            return f" in {'(' if self.low_open else '['}{low:g}, {high:g}]"
        if low is not None:
            return f" {'>' if self.low_open else '>='} {low:g}"
        if high is not None:
            return f" <= {high:g}"
        return ""

    def default_text(self, command: str | None = None) -> str:
        """The default as a user reads it: '0.2 s', 'auto', 'unset: no chord limit'."""
        value = self.default_for(command)
        if value is None and self.words is None:
            return f"unset: {self.unset_means}" if self.unset_means else "unset"
        text = self.external(value)
        if isinstance(text, bool):
            text = "true" if text else "false"
        elif isinstance(text, float):
            text = f"{text:g}"
        elif text == "":
            text = "''"
        return f"{text} {self.unit}".rstrip() if self.unit and not isinstance(value, bool) else str(text)


def _is_type(value, kind: type) -> bool:
    if isinstance(value, bool):
        return kind is bool
    if kind is float:
        return isinstance(value, numbers.Real)
    if kind is int:
        return isinstance(value, numbers.Integral)
    return isinstance(value, kind)


def settings_of(cls) -> tuple[Setting, ...]:
    """The settings of a dataclass (or instance), in field order."""
    return tuple(f.metadata[METADATA_KEY] for f in dataclasses.fields(cls) if METADATA_KEY in f.metadata)


def field_names(cls) -> dict[str, str]:
    """Setting name -> field name (they differ where a core field keeps the thesis' symbol:
    FeedLimits.V_max holds the setting v_max)."""
    return {f.metadata[METADATA_KEY].name: f.name for f in dataclasses.fields(cls) if METADATA_KEY in f.metadata}


def check_fields(obj, where: str) -> None:
    """Check and normalize every checked setting of a frozen dataclass instance (in
    ``__post_init__``); messages start with ``where``."""
    for f in dataclasses.fields(obj):
        setting = f.metadata.get(METADATA_KEY)
        if setting is None or not setting.checked:
            continue
        try:
            object.__setattr__(obj, f.name, setting.check(getattr(obj, f.name)))
        except InputError as error:
            raise InputError(f"{where}: {error}") from None
