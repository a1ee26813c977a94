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
the parameter names (:data:`PARAMETER_KEYS`) onto :class:`RunConfig` fields.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.pipeline.config import RunConfig

# ROS parameter name -> RunConfig field. Empty strings / zeros mean "unset" for optional ones
# (ROS parameters have no null).
PARAMETER_KEYS = {
    "machine": "machine", "controller": "controller", "feedforward": "feedforward", "branch": "branch",
    "settle_time": "settle_time", "v_max": "v_max", "a_max": "a_max", "j_max": "j_max",
    "chord_error": "chord_error", "k_star": "k_star", "profile": "profile", "eps_mse": "eps_mse",
    "thesis_curve": "thesis_curve",
    "quantize": "quantize", "check_strokes": "check_strokes",
}
_UNSET = {"controller": "", "feedforward": "", "chord_error": 0.0, "k_star": 0.0}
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


def run_parameters(params: Mapping[str, Any]) -> dict[str, Any]:
    """RunConfig keyword arguments from ROS parameter values (unknown names are skipped)."""
    out = {}
    for name, field in PARAMETER_KEYS.items():
        if name not in params:
            continue
        value = params[name]
        if name in _UNSET and value == _UNSET[name]:
            value = None
        out[field] = value
    return out


def run_config_from_params(path, **overrides) -> RunConfig:
    """RunConfig from the wildcard section of ``path``; ``overrides`` (not None) win."""
    sections = read_params_file(path)
    merged: dict[str, Any] = {}
    for key in _WILDCARDS:
        merged.update(sections.get(key, {}))
    kwargs = run_parameters(merged)
    kwargs.update({k: v for k, v in overrides.items() if v is not None})
    return RunConfig(**kwargs)
