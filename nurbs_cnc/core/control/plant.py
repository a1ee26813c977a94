"""Per-axis drive plant: the normalized rigid body of Eq. 4.97 / 5.33, sampled with a zero-order hold.

    m q''(t) + c q'(t) = u(t) - T_d(t)

``q`` is the axis position in the axis unit (mm or rad), ``u`` the DAC voltage [V], ``T_d`` a
disturbance expressed in volts (``d = T_d / (K_a K_t)`` of Eq. 5.33), ``m = J/(K_a K_t K_e)``
[V s^2/unit] and ``c = B/(K_a K_t K_e)`` [V s/unit]. Between samples the effort is held constant,
so the exact discrete model is x_{k+1} = Phi x_k + Gamma (u_k - d_k) with x = [q, q'] (Eq. 5.5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from nurbs_cnc.core.checks import finite_number
from nurbs_cnc.core.errors import InputError

__all__ = ["DriveDynamics", "DrivePlant", "Measurement", "zoh_matrices"]


class Measurement(NamedTuple):
    """What the servo sees at a sample: encoder ``position`` (quantized, axis unit) and the
    ``velocity`` estimate (backward difference of successive encoder positions, unit/s)."""

    position: float
    velocity: float


@dataclass(frozen=True)
class DriveDynamics:
    """Normalized drive dynamics of one axis (Eq. 4.97): ``m`` [V s^2/unit], ``c`` [V s/unit].

    Build from the thesis' tables with :meth:`from_linear_motor` (Table 4.3),
    :meth:`from_rotary` (Table 5.1 plus the overall gain) or directly (Table 4.5).
    """

    m: float
    c: float
    unit: str = "mm"

    def __post_init__(self):
        object.__setattr__(self, "m", finite_number(self.m, "drive inertia m [V s^2/unit]", positive=True))
        object.__setattr__(self, "c", finite_number(self.c, "drive damping c [V s/unit]", nonnegative=True))
        if self.unit not in ("mm", "rad"):
            raise InputError(f"drive unit must be 'mm' or 'rad', got {self.unit!r}")

    @classmethod
    def from_linear_motor(cls, amplifier_gain: float, force_constant: float, encoder_gain: float,
                          mass: float, damping: float) -> "DriveDynamics":
        """Table 4.3: K_a [A/V], K_t [N/A], K_e [mm/m], mass [kg], b [N s/m] -> m, c per mm."""
        gain = (finite_number(amplifier_gain, "K_a [A/V]", positive=True)
                * finite_number(force_constant, "K_t [N/A]", positive=True)
                * finite_number(encoder_gain, "K_e [mm/m]", positive=True))
        return cls(finite_number(mass, "mass [kg]", positive=True) / gain,
                   finite_number(damping, "damping b [N s/m]", nonnegative=True) / gain, "mm")

    @classmethod
    def from_rotary(cls, inertia: float, damping: float, gain: float, unit: str = "mm") -> "DriveDynamics":
        """Table 5.1: J [kg m^2], B [N m s/rad] and the overall gain K_a K_t K_e (torque per volt
        times encoder units per motor radian), so that m = J/(K_a K_t K_e), c = B/(K_a K_t K_e)."""
        gain = finite_number(gain, "K_a K_t K_e", positive=True)
        return cls(finite_number(inertia, "J [kg m^2]", positive=True) / gain,
                   finite_number(damping, "B [N m s/rad]", nonnegative=True) / gain, unit)

    @property
    def time_constant(self) -> float:
        """Mechanical time constant tau_v = m/c [s] (Eq. 5.4); inf for an undamped drive."""
        return math.inf if self.c == 0.0 else self.m / self.c

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (A (2, 2), B (2, 1)) for the state [q, q'] and the input u - d."""
        return (np.array([[0.0, 1.0], [0.0, -self.c / self.m]]), np.array([[0.0], [1.0 / self.m]]))

    def discretize(self, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact ZOH pair (Phi (2, 2), Gamma (2,)) at ``sample_time`` [s]."""
        return zoh_matrices(self, finite_number(sample_time, "sample time [s]", positive=True))

    def transfer_function(self, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
        """ZOH transfer function position/voltage (Eq. 5.5) as (num, den), descending powers of z."""
        phi, gamma = self.discretize(sample_time)
        # (z I - Phi)^-1 Gamma, first row, with Phi upper triangular [[1, p12], [0, p22]].
        p12, p22 = phi[0, 1], phi[1, 1]
        num = np.array([gamma[0], p12 * gamma[1] - p22 * gamma[0]])
        den = np.array([1.0, -(1.0 + p22), p22])
        return num, den


def zoh_matrices(dynamics: DriveDynamics, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi = e^{A dt}, Gamma = int_0^dt e^{A s} ds B from one exponential of the augmented
    matrix [[A, B], [0, 0]] (Van Loan); exact also for c = 0 and for a tiny c dt."""
    phi, gamma = _zoh(dynamics.m, dynamics.c, float(dt))
    return np.array(phi), np.array(gamma)


@lru_cache(maxsize=256)
def _zoh(m: float, c: float, dt: float):
    augmented = np.zeros((3, 3))
    augmented[0, 1] = 1.0
    augmented[1, 1] = -c / m
    augmented[1, 2] = 1.0 / m
    e = expm(augmented * dt)
    return tuple(map(tuple, e[:2, :2])), tuple(e[:2, 2])


class DrivePlant:
    """Simulated drive of one axis, advanced one sample per :meth:`step`.

    Parameters
    ----------
    dynamics : DriveDynamics
    sample_time : float
        Ts [s]; the effort is held over [t_k, t_k + Ts).
    dac_limit : float
        The DAC clips the effort to +-dac_limit [V] (Sec. 5.2: +-10 V).
    encoder_resolution : float
        Encoder increment [unit]; the measured position is the nearest multiple. 0 = ideal.
    coulomb_friction : float
        Coulomb (and breakaway) friction level [V]; 0 disables it. A moving axis that would
        reverse within a sample stops at the exact instant its velocity reaches zero and stays
        stuck while |u - d| <= coulomb_friction.
    name : str
        Axis name, used in error messages.

    The measured velocity is the backward difference of successive encoder positions over Ts
    (what a position-only encoder interface provides); after :meth:`reset` it is ``v0``.
    """

    def __init__(self, dynamics: DriveDynamics, sample_time: float, *, dac_limit: float = 10.0,
                 encoder_resolution: float = 0.0, coulomb_friction: float = 0.0, name: str = "axis"):
        self.dynamics = dynamics
        self.name = str(name)
        self.sample_time = finite_number(sample_time, f"axis {name!r}: sample time [s]", positive=True)
        self.dac_limit = finite_number(dac_limit, f"axis {name!r}: DAC limit [V]", positive=True)
        self.encoder_resolution = finite_number(encoder_resolution, f"axis {name!r}: encoder resolution",
                                          nonnegative=True)
        self.coulomb_friction = finite_number(coulomb_friction, f"axis {name!r}: Coulomb friction [V]",
                                        nonnegative=True)
        phi, gamma = dynamics.discretize(self.sample_time)
        self.phi, self.gamma = phi, gamma
        # Scalars: a 2-state update in Python floats is several times cheaper than numpy calls.
        self._p12, self._p22 = float(phi[0, 1]), float(phi[1, 1])
        self._g1, self._g2 = float(gamma[0]), float(gamma[1])
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self, q0: float = 0.0, v0: float = 0.0) -> Measurement:
        """Put the axis at position ``q0``, velocity ``v0``; returns the measurement there."""
        self._q = finite_number(q0, f"axis {self.name!r}: initial position")
        self._v = finite_number(v0, f"axis {self.name!r}: initial velocity")
        self.steps = 0
        self.last_effort = 0.0
        self.saturated = False
        self._y = self._quantize(self._q)
        self._yv = self._v
        return Measurement(self._y, self._yv)

    @property
    def state(self) -> np.ndarray:
        """True [position, velocity] (2,), a copy."""
        return np.array([self._q, self._v])

    @property
    def position(self) -> float:
        """True position [unit] (not quantized)."""
        return self._q

    @property
    def velocity(self) -> float:
        """True velocity [unit/s]."""
        return self._v

    @property
    def time(self) -> float:
        return self.steps * self.sample_time

    def measure(self) -> Measurement:
        """The measurement at the current sample, without advancing."""
        return Measurement(self._y, self._yv)

    def _quantize(self, q: float) -> float:
        res = self.encoder_resolution
        return q if res == 0.0 else res * round(q / res)

    # -- dynamics ------------------------------------------------------------------------------
    def step(self, effort: float, disturbance: float = 0.0) -> Measurement:
        """Hold ``effort`` [V] (DAC-clipped) and ``disturbance`` [V] for one sample; returns the
        measurement at the next sample."""
        u = float(effort)
        if not math.isfinite(u):
            raise InputError(f"axis {self.name!r}: effort at step {self.steps} must be finite, got {effort!r}")
        d = float(disturbance)
        if not math.isfinite(d):
            raise InputError(f"axis {self.name!r}: disturbance at step {self.steps} must be finite, "
                             f"got {disturbance!r}")
        lim = self.dac_limit
        self.saturated = u > lim or u < -lim
        if self.saturated:
            u = lim if u > 0.0 else -lim
        self.last_effort = u
        f = u - d
        if self.coulomb_friction == 0.0:
            q, v = self._q, self._v
            self._q = q + self._p12 * v + self._g1 * f
            self._v = self._p22 * v + self._g2 * f
        else:
            self._q, self._v = self._step_with_friction(self._q, self._v, f)
        self.steps += 1
        y = self._quantize(self._q)
        self._yv = (y - self._y) / self.sample_time
        self._y = y
        return Measurement(y, self._yv)

    def _propagate(self, q: float, v: float, f: float, dt: float) -> tuple[float, float]:
        if dt == self.sample_time:
            return q + self._p12 * v + self._g1 * f, self._p22 * v + self._g2 * f
        phi, gamma = zoh_matrices(self.dynamics, dt)
        return (q + phi[0, 1] * v + gamma[0] * f, phi[1, 1] * v + gamma[1] * f)

    def _step_with_friction(self, q: float, v: float, f: float) -> tuple[float, float]:
        fc = self.coulomb_friction
        if v == 0.0:
            return self._break_away(q, f, self.sample_time)
        net = f - math.copysign(fc, v)
        q1, v1 = self._propagate(q, v, net, self.sample_time)
        if v1 == 0.0 or (v1 > 0.0) == (v > 0.0):
            return q1, v1
        # Friction reverses the motion inside the sample: stop exactly where v reaches zero.
        t_stop = self._time_to_rest(v, net)
        q_stop, _ = self._propagate(q, v, net, t_stop)
        return self._break_away(q_stop, f, self.sample_time - t_stop)

    def _break_away(self, q: float, f: float, dt: float) -> tuple[float, float]:
        fc = self.coulomb_friction
        if abs(f) <= fc or dt <= 0.0:
            return q, 0.0
        return self._propagate(q, 0.0, f - math.copysign(fc, f), dt)

    def _time_to_rest(self, v: float, net: float) -> float:
        """Time for velocity v to reach 0 under the constant net force ``net`` (opposing v)."""
        m, c = self.dynamics.m, self.dynamics.c
        if c == 0.0:
            return -m * v / net
        # v(t) = e^{-c t/m} v + (1 - e^{-c t/m}) net/c = 0
        v_inf = net / c
        return (m / c) * math.log((v_inf - v) / v_inf)
