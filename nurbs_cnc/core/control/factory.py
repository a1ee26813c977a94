"""Plants and controllers for every axis of a :class:`~nurbs_cnc.core.machine.Machine`.

Machine file, ``plant`` section::

    plant:
      dac_limit_V: 10.0
      encoder_resolution: {x: 0.001, y: 0.001}     # or one number for all axes
      coulomb_friction_V: 0.0                      # optional, scalar or per axis
      axes:
        x: {m: 0.00162, c: 0.00681}                                        # Table 4.5
        x: {Ka_A_per_V: .., Kt_N_per_A: .., Ke_mm_per_m: .., mass_kg: .., damping_Ns_per_m: ..}  # Table 4.3
        x: {J_kgm2: .., B_Nms_per_rad: .., Ka_Kt_Ke: ..}                   # Table 5.1 + gain

``controller`` section: ``type`` names the default; one sub-mapping per type holds its
parameters. Every parameter is one number for all axes or a mapping ``{axis: number}``::

    controller:
      type: loop_shaping
      loop_shaping: {bandwidth_hz: 15.0, phase_margin_deg: 60.0}
      pole_placement: {natural_frequency_rad_s: {x: 50, y: 40}, damping: 0.9}

A controller spec ``{type: T, key: value, ...}`` starts from the machine's section for T. If the
spec sets any design parameter, the machine's design parameters for T are dropped (a spec that
gives ``crossover_rad_s`` must not inherit ``bandwidth_hz``); the options (feedforward,
discretization, anti_windup, zoh_compensation) are merged key by key.

Parameters per type (explicit gains, or a design target and the helpers of :mod:`.design`):

* pid: kp, ki, kd, derivative_filter_s
* lead_lag: kc, alpha, tc_s, ki  |  crossover_rad_s or bandwidth_hz, phase_margin_deg, ki_ratio
* loop_shaping: kc, alpha, crossover_rad_s, ki  |  crossover_rad_s or bandwidth_hz,
  phase_margin_deg, ki_ratio, alpha (optional: fixes the lead)
* pole_placement: natural_frequency_rad_s or bandwidth_hz, damping, cancel_zeros,
  observer_frequency_rad_s
* sliding_mode: lambda, ks, rho, d_min, d_max
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from nurbs_cnc.core.checks import finite_number
from nurbs_cnc.core.control.analysis import LoopAnalysis, UnstableDesignError, check_stability
from nurbs_cnc.core.control.base import AxisController
from nurbs_cnc.core.control.design import design_lead_lag, design_loop_shaping, design_pole_placement
from nurbs_cnc.core.control.feedforward import InversePlantFeedforward, check_mode
from nurbs_cnc.core.control.lead_lag import LeadLag
from nurbs_cnc.core.control.loop_shaping import LoopShaping
from nurbs_cnc.core.control.pid import PID
from nurbs_cnc.core.control.plant import DriveDynamics, DrivePlant
from nurbs_cnc.core.control.sliding_mode import SlidingMode
from nurbs_cnc.core.control.spec import CONTROLLER_TYPES, OPTIONS, PARAMETERS
from nurbs_cnc.core.errors import InputError

__all__ = ["CONTROLLER_TYPES", "ServoAxis", "build_axes", "build_controller", "build_controllers",
           "build_plant", "build_plants", "drive_dynamics", "resolve_spec"]

_PLANT_FORMS = (
    ("m", "c"),
    ("Ka_A_per_V", "Kt_N_per_A", "Ke_mm_per_m", "mass_kg", "damping_Ns_per_m"),
    ("J_kgm2", "B_Nms_per_rad", "Ka_Kt_Ke"),
)


def _where(machine, section: str) -> str:
    return f"machine {machine.name!r} ({machine.source}): {section}"


def _per_axis(machine, value, axis: str, where: str):
    """A parameter given once or as {axis: value}."""
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(machine.axis_names))
        if unknown:
            raise InputError(f"{where} names axis {unknown[0]!r} which machine {machine.name!r} does not have; "
                             f"axes: {machine.axis_names}")
        if axis not in value:
            raise InputError(f"{where} has no value for axis {axis!r}")
        return value[axis]
    return value


# -- plants --------------------------------------------------------------------------------------
def drive_dynamics(machine, axis: str) -> DriveDynamics:
    """The normalized dynamics of ``axis`` from the machine's ``plant.axes`` entry."""
    unit = machine.axis(axis).unit
    entries = (machine.plant or {}).get("axes") or {}
    where = _where(machine, f"plant.axes.{axis}")
    if axis not in entries:
        raise InputError(f"{where} is missing")
    raw = dict(entries[axis])
    for form in _PLANT_FORMS:
        if set(raw) == set(form):
            values = [finite_number(raw[k], f"{where}.{k}") for k in form]
            try:
                if form[0] == "m":
                    return DriveDynamics(values[0], values[1], unit)
                if form[0] == "Ka_A_per_V":
                    dyn = DriveDynamics.from_linear_motor(*values)
                    return DriveDynamics(dyn.m, dyn.c, unit)
                return DriveDynamics.from_rotary(values[0], values[1], values[2], unit)
            except InputError as exc:
                raise InputError(f"{where}: {exc}") from None
    raise InputError(f"{where} must have exactly the keys of one form: "
                     + " | ".join("{" + ", ".join(f) + "}" for f in _PLANT_FORMS) + f"; got {sorted(raw)}")


def build_plant(machine, axis: str, *, quantize: bool = True, coulomb_friction: float | None = None) -> DrivePlant:
    """The simulated drive of ``axis``: dynamics, DAC limit, encoder resolution (unless
    ``quantize`` is False) and Coulomb friction (machine value unless given)."""
    section = machine.plant or {}
    dynamics = drive_dynamics(machine, axis)
    dac = finite_number(section.get("dac_limit_V", 10.0), _where(machine, "plant.dac_limit_V"))
    res = _per_axis(machine, section.get("encoder_resolution", 0.0), axis,
                    _where(machine, "plant.encoder_resolution"))
    res = finite_number(res, _where(machine, f"plant.encoder_resolution.{axis}")) if quantize else 0.0
    if coulomb_friction is None:
        coulomb_friction = _per_axis(machine, section.get("coulomb_friction_V", 0.0), axis,
                                     _where(machine, "plant.coulomb_friction_V"))
    fc = finite_number(coulomb_friction, _where(machine, f"plant.coulomb_friction_V.{axis}"))
    return DrivePlant(dynamics, machine.sample_time, dac_limit=dac, encoder_resolution=res,
                      coulomb_friction=fc, name=axis)


def build_plants(machine, **options) -> dict[str, DrivePlant]:
    """One plant per axis, in the machine's axis order."""
    return {axis: build_plant(machine, axis, **options) for axis in machine.axis_names}


# -- controllers ---------------------------------------------------------------------------------
def resolve_spec(machine, spec: Mapping[str, Any] | str | None = None) -> dict[str, Any]:
    """The effective controller spec: machine defaults overlaid with ``spec`` (a mapping or just
    a type name). Returns ``{'type': T, **parameters}``; unknown types and keys are errors."""
    section = dict(machine.controller or {})
    stray = sorted(set(section) - {"type", *CONTROLLER_TYPES})
    if stray:
        raise InputError(f"{_where(machine, 'controller')}: unknown key {stray[0]!r}; expected 'type' and "
                         f"per-type sections {', '.join(CONTROLLER_TYPES)}")
    if isinstance(spec, str):
        spec = {"type": spec}
    spec = dict(spec or {})
    kind = spec.pop("type", None) or section.get("type")
    if kind not in PARAMETERS:
        raise InputError(f"unknown controller type {kind!r}; accepted: {', '.join(CONTROLLER_TYPES)}")
    base = section.get(kind) or {}
    if not isinstance(base, Mapping):
        raise InputError(f"{_where(machine, f'controller.{kind}')} must be a mapping")
    accepted = set(PARAMETERS[kind]) | set(OPTIONS)
    for source, mapping in (("machine " + _where(machine, f"controller.{kind}"), base), ("controller spec", spec)):
        unknown = sorted(set(mapping) - accepted)
        if unknown:
            raise InputError(f"{source}: unknown parameter {unknown[0]!r} for {kind}; accepted: "
                             f"{', '.join(PARAMETERS[kind] + OPTIONS)}")
    if any(k in PARAMETERS[kind] for k in spec):
        base = {k: v for k, v in base.items() if k in OPTIONS}
    return {"type": kind, **base, **spec}


@dataclass(frozen=True)
class ServoAxis:
    """One axis ready to run: its plant, its controller and the loop analysis."""

    name: str
    plant: DrivePlant
    controller: AxisController
    analysis: LoopAnalysis


def build_controller(machine, axis: str, spec=None, plant: DrivePlant | None = None) -> AxisController:
    """The controller of ``axis`` for ``spec`` (see :func:`resolve_spec`), checked for stability
    against the axis' plant (:class:`~.analysis.UnstableDesignError` otherwise)."""
    return _build(machine, axis, resolve_spec(machine, spec), plant)[0]


def _build(machine, axis, resolved, plant):
    machine.axis(axis)
    kind = resolved["type"]
    plant = plant or build_plant(machine, axis)
    if abs(plant.sample_time - machine.sample_time) > 1e-12 * machine.sample_time:
        raise InputError(f"axis {axis!r}: plant sample time {plant.sample_time} s differs from machine "
                         f"{machine.name!r}'s {machine.sample_time} s")
    dyn, ts = plant.dynamics, plant.sample_time
    where = f"controller {kind} for axis {axis!r}"

    def get(key, default=None):
        if key not in resolved:
            return default
        return _per_axis(machine, resolved[key], axis, f"{where}: parameter {key!r}")

    def num(key, default=None):
        value = get(key, default)
        return None if value is None else finite_number(value, f"{where}: {key}")

    ff_mode = check_mode(get("feedforward", "velocity_acceleration" if kind == "sliding_mode" else "none"))
    method = get("discretization", "tustin")
    common = {"effort_limit": plant.dac_limit, "anti_windup": bool(get("anti_windup", True))}
    if kind != "sliding_mode" and ff_mode != "none":
        common["feedforward"] = InversePlantFeedforward(dyn.m, dyn.c, ts, ff_mode,
                                                        bool(get("zoh_compensation", True)))
    try:
        if kind == "pid":
            ctrl = PID(num("kp", 0.0), num("ki", 0.0), num("kd", 0.0), ts,
                       derivative_filter=num("derivative_filter_s"), discretization=method, **common)
        elif kind in ("loop_shaping", "lead_lag") and get("kc") is not None:
            targets = [k for k in ("bandwidth_hz", "phase_margin_deg", "ki_ratio") if k in resolved]
            if targets:
                raise InputError(f"explicit gains (kc) and the design target {targets[0]!r} exclude each other")
            if kind == "loop_shaping":
                ctrl = LoopShaping(num("kc"), num("alpha"), num("crossover_rad_s"), num("ki"), ts,
                                   discretization=method, **common)
            else:
                ctrl = LeadLag(num("kc"), num("alpha"), num("tc_s"), num("ki"), ts, discretization=method, **common)
        elif kind in ("loop_shaping", "lead_lag"):
            target = {"crossover": num("crossover_rad_s"), "bandwidth_hz": num("bandwidth_hz"),
                      "phase_margin_deg": num("phase_margin_deg", 60.0), "ki_ratio": num("ki_ratio", 0.1),
                      "discretization": method}
            if kind == "loop_shaping":
                ctrl = design_loop_shaping(dyn, ts, alpha=num("alpha"), **target).controller(**common)
            else:
                ctrl = design_lead_lag(dyn, ts, **target).controller(**common)
        elif kind == "pole_placement":
            design = design_pole_placement(
                dyn, ts, natural_frequency=num("natural_frequency_rad_s"), damping=num("damping", 0.9),
                bandwidth_hz=num("bandwidth_hz"), cancel_zeros=bool(get("cancel_zeros", False)),
                observer_frequency=num("observer_frequency_rad_s"))
            ctrl = design.controller(**common)
        else:
            missing = [k for k in PARAMETERS["sliding_mode"] if k not in resolved]
            if missing:
                raise InputError(f"missing parameter {missing[0]!r}; sliding_mode needs "
                                 f"{', '.join(PARAMETERS['sliding_mode'])}")
            ctrl = SlidingMode(dyn.m, dyn.c, num("lambda"), num("ks"), num("rho"), num("d_min"), num("d_max"), ts,
                               feedforward=ff_mode, **common)
    except UnstableDesignError as exc:
        raise UnstableDesignError(f"{where}: {exc}", exc.analysis) from None
    except InputError as exc:
        raise type(exc)(f"{where}: {exc}") from None
    return ctrl, check_stability(dyn, ts, ctrl, axis=axis), plant


def build_controllers(machine, spec=None, plants: Mapping[str, DrivePlant] | None = None) -> dict[str, AxisController]:
    """One controller per axis, in the machine's axis order."""
    resolved = resolve_spec(machine, spec)
    plants = plants or {}
    return {axis: _build(machine, axis, resolved, plants.get(axis))[0] for axis in machine.axis_names}


def build_axes(machine, spec=None, **plant_options) -> dict[str, ServoAxis]:
    """Plants, controllers and loop analyses for every axis."""
    resolved = resolve_spec(machine, spec)
    out = {}
    for axis in machine.axis_names:
        ctrl, analysis, plant = _build(machine, axis, resolved, build_plant(machine, axis, **plant_options))
        out[axis] = ServoAxis(axis, plant, ctrl, analysis)
    return out
