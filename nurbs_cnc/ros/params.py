"""ROS parameters generated from the settings schema (nurbs_cnc.core.settings), with the
descriptors ``ros2 param describe`` shows (type, range, choices, read-only), loaded from
``--ros-args -p name:=value`` or ``--params-file``.

:func:`declare` declares a node's settings and returns their values (external form: 0.0 or ''
stands for unset) as a plain dict, so the node body works on values, not rclpy objects. What
ROS users expect, and rclpy alone does not give:

* an integer is accepted for a float parameter (``-p alpha:=0``, ``ros2 param set ... v_max
  200``, ``a_max: 1000`` in a params file): rclpy types a parameter by its default and refuses
  an INTEGER for a DOUBLE. At start-up each setting is first declared dynamically typed, which
  takes the override as it is; the value is checked, converted and the setting declared again
  with its real descriptor. At run time a pre-set callback turns the integer into a double.
* start-up-only settings (``live=False``) are read-only: a running node refuses them instead of
  answering success and changing nothing.
* every refusal is one clear message: at start-up an InputError naming the parameter, the
  accepted values and unit, and the value (the node prints it and exits 2); at run time the
  reason of the SetParametersResult; never a traceback.
"""
from __future__ import annotations

from typing import Any, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.parameter import Parameter

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.settings import Setting

__all__ = ["declare", "descriptor", "describe"]

_ROS_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
              float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
_TYPE_NAMES = {bool: "bool", int: "integer", float: "double", str: "string"}


def _ros_type(setting: Setting) -> type:
    return str if setting.words is not None else setting.type


def describe(setting: Setting) -> str:
    """The description text: help, unit, what unset means, start-up only."""
    text = setting.help + (f" [{setting.unit}]" if setting.unit and setting.type is not bool else "")
    if setting.unset is not None:
        shown = repr(setting.unset) if setting.unset != "" else "''"
        text += f"; {shown} = {setting.unset_means or 'unset'}"
    if not setting.live:
        text += "; start-up only (read-only: restart the node to change it)"
    return text


def descriptor(setting: Setting) -> ParameterDescriptor:
    kind = _ros_type(setting)
    d = ParameterDescriptor(name=setting.name, type=_ROS_TYPES[kind], description=describe(setting),
                            read_only=not setting.live)
    words = tuple(setting.words) if setting.words is not None else setting.choices
    if words:
        shown = (("''",) if setting.unset == "" else ()) + tuple(words)
        d.additional_constraints = "one of: " + ", ".join(shown)
    elif kind is float:
        d.additional_constraints = "a number" + setting.range_text() + " (integers are accepted)"
    if kind is int and (setting.low is not None or setting.high is not None):
        low = setting.low if setting.low is not None else -(2**63)
        if setting.unset is not None:
            low = min(low, setting.unset)
        d.integer_range = [IntegerRange(from_value=int(low), to_value=int(setting.high if setting.high is not None
                                                                         else 2**63 - 1), step=0)]
    elif kind is float and (setting.low is not None or setting.high is not None):
        low = setting.low if setting.low is not None else -1.7976931348623157e308
        if setting.unset is not None:
            low = min(low, setting.unset)
        d.floating_point_range = [FloatingPointRange(
            from_value=float(low), to_value=float(setting.high if setting.high is not None else 1.7976931348623157e308),
            step=0.0)]
    return d


def _checked(setting: Setting, value: Any) -> Any:
    """``value`` (external) checked and in the parameter's type, or InputError."""
    kind = _ros_type(setting)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise InputError(f"parameter {setting.name} must be a {_TYPE_NAMES[kind]} ({setting.requirement()}), "
                         f"got {value!r}")
    try:
        setting.check_external(value)
    except InputError as error:
        unset = f"; {setting.unset!r} = {setting.unset_means or 'unset'}" if setting.unset not in (None, "") else ""
        raise InputError(f"parameter {error}{unset}") from None
    return value


def _declare_one(node, setting: Setting) -> Any:
    default = setting.external(setting.default)
    # dynamically typed first: it takes an override of any type, which is then checked here
    probe = node.declare_parameter(setting.name, default, ParameterDescriptor(dynamic_typing=True)).value
    node.undeclare_parameter(setting.name)
    value = _checked(setting, probe)
    return node.declare_parameter(setting.name, value, descriptor(setting), ignore_override=True).value


def declare(node, settings: Sequence[Setting]) -> dict[str, Any]:
    """Declare ``settings`` on ``node`` and return {name: value} (external form)."""
    by_name = {s.name: s for s in settings}
    values = {s.name: _declare_one(node, s) for s in settings}

    def to_double(parameters):
        """An INTEGER for a float setting becomes a DOUBLE before rclpy checks its type."""
        out = []
        for p in parameters:
            s = by_name.get(p.name)
            if s is not None and _ros_type(s) is float and p.type_ == Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    def check(parameters) -> SetParametersResult:
        for p in parameters:
            s = by_name.get(p.name)
            if s is None:
                continue
            if p.type_ == Parameter.Type.NOT_SET:
                return SetParametersResult(successful=False, reason=f"parameter {p.name} cannot be unset"
                                           + (f"; set it to {s.unset!r} for {s.unset_means}" if s.unset_means else ""))
            try:
                _checked(s, p.value)
            except InputError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    node.add_pre_set_parameters_callback(to_double)
    node.add_on_set_parameters_callback(check)
    return values
