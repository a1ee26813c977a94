"""Parameter declarations with descriptors and ranges (shown by ``ros2 param describe``), loaded
from ``--ros-args -p name:=value`` or ``--params-file``.

Each node lists its parameters as :class:`Param` rows; :func:`declare` declares them all and
returns their values as a plain dict, so the node body works on values, not rclpy objects.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str
    low: float | None = None       # inclusive range for int / float parameters
    high: float | None = None
    read_only: bool = False
    choices: Sequence[str] | None = None


def _descriptor(p: Param) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(name=p.name, description=p.description, read_only=p.read_only)
    if p.choices:
        descriptor.additional_constraints = "one of: " + ", ".join(p.choices)
    if p.low is not None or p.high is not None:
        if isinstance(p.default, bool):
            raise TypeError(f"parameter {p.name}: a bool has no range")
        if isinstance(p.default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(p.low if p.low is not None else -(2**63)),
                to_value=int(p.high if p.high is not None else 2**63 - 1), step=0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(p.low if p.low is not None else -1e308),
                to_value=float(p.high if p.high is not None else 1e308), step=0.0)]
    return descriptor


def declare(node, params: Sequence[Param]) -> dict[str, Any]:
    """Declare ``params`` on ``node`` and return {name: value}. Out-of-range values given at
    start-up are refused by rclpy itself with the range in the message."""
    by_name = {p.name: p for p in params}
    for p in params:
        node.declare_parameter(p.name, p.default, _descriptor(p))

    def check_choices(changes) -> SetParametersResult:
        for change in changes:
            spec = by_name.get(change.name)
            if spec and spec.choices and change.value not in spec.choices:
                return SetParametersResult(
                    successful=False,
                    reason=f"{change.name} must be one of {', '.join(spec.choices)}, got {change.value!r}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(check_choices)
    values = {p.name: node.get_parameter(p.name).value for p in params}
    for p in params:
        if p.choices and values[p.name] not in p.choices:
            raise ValueError(f"parameter {p.name} must be one of {', '.join(p.choices)}, "
                             f"got {values[p.name]!r}")
    return values
