"""Batch closed-loop simulation built on the per-step objects.

Each sample k runs exactly what the servo and drive-plant nodes run for one message:
``u_k = controller.step(reference_k, measurement_k)`` then ``measurement_{k+1} = plant.step(u_k)``.
The axes of these machines are decoupled (diagonal M and C, Eq. 4.97), so the loops run axis
by axis; the numbers are the ones a lockstep run over all axes produces.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from nurbs_cnc.core.control.base import AxisController
from nurbs_cnc.core.control.plant import DrivePlant
from nurbs_cnc.core.errors import InputError

__all__ = ["ClosedLoopResult", "simulate"]


@dataclass(frozen=True)
class ClosedLoopResult:
    """Arrays are (N, n_axes) in the axes' order, sample k at time k Ts.

    ``positions``/``velocities`` are the true axis states at t_k, ``measured`` the encoder,
    ``efforts`` the DAC output held over [t_k, t_k+1) [V], ``tracking_error`` = reference -
    positions, ``saturated`` where the controller's demand exceeded the DAC range. ``status`` is 'ok' or 'saturated'.
    """

    axis_names: tuple[str, ...]
    time: np.ndarray
    reference: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    measured: np.ndarray
    efforts: np.ndarray
    tracking_error: np.ndarray
    saturated: np.ndarray
    status: str

    @property
    def max_tracking_error(self) -> np.ndarray:
        """max_k |e_k| per axis, (n_axes,)."""
        return np.max(np.abs(self.tracking_error), axis=0)


def _matrix(values, name: str, shape) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim == 1 and shape[1] == 1:
        array = array[:, None]
    if array.shape != shape:
        raise InputError(f"{name} must have shape {shape} (samples, axes), got {array.shape}")
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        k, j = bad[0]
        raise InputError(f"{name}[{k}, {j}] (sample {k}, axis {j}) is not finite: {array[k, j]!r}")
    return array


def simulate(plants: Mapping[str, DrivePlant] | Sequence[DrivePlant],
             controllers: Mapping[str, AxisController] | Sequence[AxisController],
             positions, velocities=None, accelerations=None, *, disturbance=None,
             start_at_reference: bool = True) -> ClosedLoopResult:
    """Run every axis loop over a whole reference.

    Parameters
    ----------
    plants, controllers
        One per axis, same order (or mappings with the same keys, as from the factory).
    positions : (N, n_axes)
        Reference positions [unit]; ``velocities``/``accelerations`` likewise [unit/s, unit/s^2]
        (central differences of the positions when omitted).
    disturbance : (N, n_axes), optional
        T_d of Eq. 4.97 in volts, held over each sample.
    start_at_reference : bool
        Reset each plant to the first reference sample (else to rest at 0).

    Plants and controllers are reset first, so the same call gives bit-identical results.
    """
    if isinstance(plants, Mapping) != isinstance(controllers, Mapping):
        raise InputError("plants and controllers must both be mappings or both be sequences")
    if isinstance(plants, Mapping):
        if list(plants) != list(controllers):
            raise InputError(f"plants {tuple(plants)} and controllers {tuple(controllers)} must name the same axes "
                             "in the same order")
        names = tuple(plants)
        plants, controllers = list(plants.values()), list(controllers.values())
    else:
        plants, controllers = list(plants), list(controllers)
        if len(plants) != len(controllers):
            raise InputError(f"{len(plants)} plants but {len(controllers)} controllers")
        names = tuple(p.name for p in plants)
    n = len(plants)
    if n == 0:
        raise InputError("simulate needs at least one axis")
    ref = np.asarray(positions, dtype=float)
    if ref.ndim == 1 and n == 1:
        ref = ref[:, None]
    if ref.ndim != 2 or ref.shape[1] != n or ref.shape[0] < 1:
        raise InputError(f"positions must have shape (N >= 1, {n}) for axes {names}, got {ref.shape}")
    shape = ref.shape
    ref = _matrix(ref, "positions", shape)
    for j, (p, c) in enumerate(zip(plants, controllers)):
        if abs(p.sample_time - c.sample_time) > 1e-12 * p.sample_time:
            raise InputError(f"axis {names[j]!r}: controller sample time {c.sample_time} s differs from the "
                             f"plant's {p.sample_time} s")
    ts = plants[0].sample_time
    if any(abs(p.sample_time - ts) > 1e-12 * ts for p in plants):
        raise InputError(f"all axes must share one sample time; got {[p.sample_time for p in plants]}")

    def derivative(values):
        if shape[0] < 3:
            return np.zeros(shape)
        return np.gradient(values, ts, axis=0, edge_order=2)

    vel = derivative(ref) if velocities is None else _matrix(velocities, "velocities", shape)
    acc = derivative(vel) if accelerations is None else _matrix(accelerations, "accelerations", shape)
    dist = np.zeros(shape) if disturbance is None else _matrix(disturbance, "disturbance", shape)

    q = np.empty(shape)
    v = np.empty(shape)
    y = np.empty(shape)
    u = np.empty(shape)
    sat = np.zeros(shape, dtype=bool)
    for j, (plant, ctrl) in enumerate(zip(plants, controllers)):
        ctrl.reset()
        meas = plant.reset(ref[0, j], vel[0, j]) if start_at_reference else plant.reset()
        rj, vj, aj, dj = ref[:, j].tolist(), vel[:, j].tolist(), acc[:, j].tolist(), dist[:, j].tolist()
        qj, vvj, yj, uj, sj = [], [], [], [], []
        for k in range(shape[0]):
            qj.append(plant.position)
            vvj.append(plant.velocity)
            yj.append(meas[0])
            effort = ctrl.step((rj[k], vj[k], aj[k]), meas)
            meas = plant.step(effort, dj[k])
            uj.append(plant.last_effort)
            sj.append(ctrl.saturated or plant.saturated)   # the controller clips to the DAC range itself
        q[:, j], v[:, j], y[:, j], u[:, j], sat[:, j] = qj, vvj, yj, uj, sj
    return ClosedLoopResult(names, np.arange(shape[0]) * ts, ref, q, v, y, u, ref - q, sat,
                            "saturated" if sat.any() else "ok")
