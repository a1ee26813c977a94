"""The unit convention of the ROS messages, and the one conversion between it and the machine's units.

The core, the JSON documents (toolpath, feed profile) and the CLI work in the machine's units:
mm and rad, mm/s, mm/s^2 (the thesis' tables are in mm). Every ROS message field is SI as REP 103
asks (m, rad, s; m/s, m/s^2 for derivatives), which RViz, Foxglove and robot_state_publisher assume.
The nodes convert at their boundary through the functions here and nowhere else: a length is
divided by :data:`MM_PER_M` on its way into a message and multiplied by it on its way out; a
rotary axis (rad) passes unchanged. A value that crosses a message therefore comes back as
``from_si(to_si(x))``, which may differ from x in its last bit; the offline pipeline sends its
numbers through the same round trip (:func:`through_si`), so a graph run still equals it to the bit.

Bags say which convention their messages follow in rosbag2's ``custom_data`` (metadata.yaml and
the MCAP's rosbag2 metadata record): ``nurbs_cnc.units: SI``. A bag without the key was recorded
before the messages went SI and is in mm (:func:`bag_units`).
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["MM", "MM_PER_M", "SI", "UNITS_KEY", "axis_scales", "bag_units", "custom_data", "from_si",
           "from_si_row", "machine_scales", "through_si", "to_si", "to_si_row"]

#: machine length units per SI length unit
MM_PER_M = 1000.0
#: the custom_data key of a bag's unit convention, and its two values
UNITS_KEY = "nurbs_cnc.units"
SI, MM = "SI", "mm"
_PER_SI = {"mm": MM_PER_M, "rad": 1.0}


def custom_data() -> dict[str, str]:
    """The custom_data a bag of this version's messages carries."""
    return {UNITS_KEY: SI}


def bag_units(custom: Mapping[str, str] | None, where: str = "bag") -> str:
    """:data:`SI` or :data:`MM` for a bag's custom_data; a bag without the key is mm (recorded
    before the messages went SI). InputError for a value this version does not know."""
    value = (custom or {}).get(UNITS_KEY)
    if value is None:
        return MM
    if value not in (SI, MM):
        raise InputError(f"{where}: custom_data {UNITS_KEY} = {value!r}; this version reads {SI!r} and {MM!r}")
    return value


def axis_scales(units: Sequence[str]) -> np.ndarray:
    """Machine units per SI unit of each axis, shape (n,): 1000 for a 'mm' axis, 1 for 'rad'
    (the same factor holds for the axis' velocity and acceleration: the time unit is s in both)."""
    try:
        return np.array([_PER_SI[u] for u in units])
    except KeyError as error:
        raise InputError(f"axis unit {error.args[0]!r}: the message convention knows 'mm' and 'rad'") from None


def machine_scales(machine, names: Sequence[str] | None = None) -> np.ndarray:
    """:func:`axis_scales` of a :class:`nurbs_cnc.core.machine.Machine`'s axes ``names``
    (default: all, in the machine's order)."""
    names = machine.axis_names if names is None else names
    return axis_scales([machine.axis(n).unit for n in names])


def to_si(values, scale=MM_PER_M):
    """Machine units -> SI: ``values / scale`` (a float, or an array broadcast against ``scale``,
    e.g. (n, n_axes) against :func:`axis_scales`)."""
    return values / scale


def from_si(values, scale=MM_PER_M):
    """SI -> machine units: ``values * scale``."""
    return values * scale


def through_si(values, scale=MM_PER_M):
    """``values`` as a node reads them back from an SI message: ``from_si(to_si(values))``."""
    return from_si(to_si(np.asarray(values, dtype=float), scale), scale)


def to_si_row(values: Sequence[float], scales: Sequence[float]) -> list[float]:
    """One sample's axis values -> SI, as Python floats (the per-step messages: no array made)."""
    return [v / s for v, s in zip(values, scales)]


def from_si_row(values: Sequence[float], scales: Sequence[float]) -> list[float]:
    """One sample's SI axis values -> machine units, as Python floats."""
    return [v * s for v, s in zip(values, scales)]
