"""Run settings from a ROS 2 params file, so one YAML drives both `nurbs-cnc simulate` and the
node graph (`--ros-args --params-file`).

The run-wide keys live in the wildcard section, node-specific ones under the node's name::

    /**:
      ros__parameters:
        machine: five_axis_trt
        branch: negative
    /cnc/servo_x:
      ros__parameters: {...}

:func:`run_config_from_params` reads the wildcard section (and ``/**/`` style aliases) and maps
the parameter names (:data:`PARAMETER_KEYS`) onto :class:`RunConfig` fields
(nurbs_cnc.pipeline.config.run_parameters: 0.0 or '' = unset, as on the nodes).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.pipeline.config import RUN_SETTINGS, RunConfig, run_parameters

# ROS parameter name -> RunConfig field, and the value standing for "unset" of the optional ones
# (ROS parameters have no null), both from the settings schema.
PARAMETER_KEYS = {s.name: s.name for s in RUN_SETTINGS}
UNSET = {s.name: s.unset for s in RUN_SETTINGS if s.unset is not None}
_WILDCARDS = ("/**", "**")


def read_params_file(path) -> dict[str, dict[str, Any]]:
    """{node name or '/**': {parameter: value}} of a ROS 2 params file."""
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"params file {str(p)!r} does not exist") from None
    except yaml.YAMLError as error:
        raise InputError(f"params file {str(p)!r} is not valid YAML: {error}") from None
    if not isinstance(raw, Mapping):
        raise InputError(f"params file {str(p)!r} must map node names to {{ros__parameters: ...}}")
    out = {}
    for node, section in raw.items():
        if not isinstance(section, Mapping) or not isinstance(section.get("ros__parameters"), Mapping):
            raise InputError(f"params file {str(p)!r}: section {node!r} needs a 'ros__parameters' mapping")
        out[str(node)] = dict(section["ros__parameters"])
    return out


def run_config_from_params(path, **overrides) -> RunConfig:
    """RunConfig from the wildcard section of ``path``; ``overrides`` (internal values, None =
    unset) win."""
    sections = read_params_file(path)
    merged: dict[str, Any] = {}
    for key in _WILDCARDS:
        merged.update(sections.get(key, {}))
    kwargs = run_parameters(merged)                # names that are no run setting are skipped
    kwargs.update(overrides)
    return RunConfig(**kwargs)
