"""The feed constraint curve f_lim(s) (thesis Sec. 4.4, Eq. 4.55-4.70, 4.76-4.78).

Each limit is the highest tangential feed at displacement s for which one constraint holds:

* ``feed``         C_F+: the programmed V_max.
* ``velocity``     Eq. 4.55-4.57: every |Q_s,i| f <= v_i.
* ``acceleration`` Eq. 4.76: |Q_ss,i| f^2 + |Q_s,i| A <= a_i (with |s''| = A).
* ``jerk``         Eq. 4.77: |Q_sss,i| f^3 + 3 |Q_ss,i| A f + |Q_s,i| J <= j_i, the real root.
* ``curvature``    Eq. 4.69: V_max k* / (kappa + k*).
* ``chord``        chord error ER at sample time Ts: the chord f Ts must fit a circle of radius
                   rho = 1/kappa with sagitta ER, f = (2/Ts) sqrt(rho^2 - (rho - ER)^2). Eq. 4.70 as
                   printed lacks the square on (rho - ER); this is the geometric form it stands for.

The drive constraints are solved per axis and the minimum taken (Eq. 4.59 and 4.63 state them
per axis). Eq. 4.61 and 4.65 bound them with the maxima of each normalized term taken
separately, which can mix axes; the per-axis form is exact for the same inequalities and never
lower.

Beyond the thesis: Eq. 4.76-4.77 assume the tangential A_max and J_max are within what every
drive can follow. Where the path's lever arms make |Q_s,i| A_max or |Q_s,i| J_max exceed (or
nearly exhaust) a drive's budget, the thesis' curve drops to zero or has no real root (the
5-axis spiral of Sec. 4.7 with A = 1000, J = 1e4 does so on a quarter of its length). There the
curve keeps a fraction ``min_feed_fraction`` of the cruise limit (the feed the drives allow at
s'' = s''' = 0) and the tangential acceleration and jerk are scaled down locally instead:
``A_local(s) = sigma(s) A_max``, ``J_local(s) = sigma(s) J_max``, sigma in (0, 1]. The planner sizes
every transition with the smallest A_local / J_local over its span, so the drives stay within
their limits there too. Where A_max, J_max leave at least that fraction, sigma = 1 and the curve
is the thesis' one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import InputError, LimitError

CONSTRAINTS = ("feed", "velocity", "acceleration", "jerk", "curvature", "chord")
DRIVE_CONSTRAINTS = ("velocity", "acceleration", "jerk")


def _check_positive(value, name: str, optional: bool = False) -> float | None:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return value


@dataclass(frozen=True)
class FeedLimits:
    """Tangential limits and geometric tolerances of one schedule.

    V_max [mm/s], A_max [mm/s^2], J_max [mm/s^3]; chord_error ER [mm] (None: no chord
    constraint); Ts [s] the interpolation period; k_star [1/mm] of Eq. 4.69 (None: no curvature
    rule; the thesis' 'feed halves at curvature 2 1/mm' is k_star = 2); min_feed_fraction in
    (0, 1): see the module docstring.
    """

    V_max: float
    A_max: float
    J_max: float
    chord_error: float | None = None
    Ts: float = 0.001
    k_star: float | None = None
    min_feed_fraction: float = 0.7

    def __post_init__(self):
        for name in ("V_max", "A_max", "J_max", "Ts"):
            object.__setattr__(self, name, _check_positive(getattr(self, name), name))
        for name in ("chord_error", "k_star"):
            object.__setattr__(self, name, _check_positive(getattr(self, name), name, optional=True))
        mu = self.min_feed_fraction
        if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not 0.0 < mu < 1.0:
            raise InputError(f"min_feed_fraction must be in (0, 1), got {mu!r}")

    def to_dict(self) -> dict:
        return {"V_max": self.V_max, "A_max": self.A_max, "J_max": self.J_max, "chord_error": self.chord_error,
                "Ts": self.Ts, "k_star": self.k_star, "min_feed_fraction": self.min_feed_fraction}


@dataclass(frozen=True)
class AxisLimits:
    """Per-drive velocity / acceleration / jerk limits, in machine axis order (each (n_axes,))."""

    names: tuple[str, ...]
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    units: tuple[str, ...] | None = None

    def __post_init__(self):
        n = len(self.names)
        if n == 0:
            raise InputError("AxisLimits needs at least one axis")
        for kind in ("velocity", "acceleration", "jerk"):
            values = np.asarray(getattr(self, kind), dtype=float)
            if values.shape != (n,):
                raise InputError(f"{kind} limits must have one value per axis {self.names}, got shape {values.shape}")
            bad = ~np.isfinite(values) | (values <= 0)
            if bad.any():
                i = int(np.argmax(bad))
                raise InputError(f"{kind} limit of axis {self.names[i]!r} must be finite and > 0, got {values[i]!r}")
            object.__setattr__(self, kind, values)
        if self.units is not None and len(self.units) != n:
            raise InputError(f"units must name one unit per axis {self.names}, got {self.units!r}")

    @classmethod
    def from_machine(cls, machine) -> "AxisLimits":
        """From a :class:`nurbs_cnc.core.machine.Machine` (axis order of the machine)."""
        return cls(names=tuple(machine.axis_names),
                   velocity=np.array(machine.limits("velocity")),
                   acceleration=np.array(machine.limits("acceleration")),
                   jerk=np.array(machine.limits("jerk")),
                   units=tuple(a.unit for a in machine.axes))


class ConstraintCurve:
    """Feed limit on an s-grid: the planner's input.

    Attributes (N grid points)
    --------------------------
    s : (N,) displacement [mm], s[0] = 0, strictly increasing; S = s[-1].
    feed : (N,) effective limit [mm/s], the minimum over ``limits``; > 0.
    limits : (len(CONSTRAINTS), N) each constraint's limit (inf where it does not apply).
    active : (N,) index into CONSTRAINTS of the binding constraint.
    active_axis : dict drive constraint -> (N,) index of the binding axis (-1 if none).
    A_local, J_local : (N,) the tangential acceleration / jerk a transition may use at s.
    A_max, J_max : the requested tangential bounds. Ts : interpolation period [s].

    Between grid points the curve is the linear interpolant of ``feed``; the planner keeps the
    profile under min(feed[i], feed[i+1]) on each cell, hence under the interpolant.
    """

    def __init__(self, s, feed, A_max: float, J_max: float, *, limits=None, A_local=None, J_local=None,
                 active_axis=None, axis_names=(), Ts: float = 0.001):
        s = np.asarray(s, dtype=float)
        feed = np.asarray(feed, dtype=float)
        if s.ndim != 1 or s.size < 2:
            raise InputError(f"s must be a 1-D grid of >= 2 displacements, got shape {s.shape}")
        if feed.shape != s.shape:
            raise InputError(f"feed must have the shape of s {s.shape}, got {feed.shape}")
        if not np.all(np.isfinite(s)):
            raise InputError(f"s must be finite (index {int(np.argmax(~np.isfinite(s)))})")
        if s[0] != 0.0:
            raise InputError(f"s must start at 0 mm, got s[0] = {s[0]!r}")
        steps = np.diff(s)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            raise InputError(f"s must increase strictly: s[{i + 1}] = {s[i + 1]!r} <= s[{i}] = {s[i]!r}")
        bad = np.isnan(feed) | (feed <= 0) | np.isneginf(feed)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"feed limit must be > 0 everywhere: it is {feed[i]!r} mm/s at s = {s[i]:.6g} mm "
                             f"(index {i}); the path cannot be traversed there")
        if np.isinf(feed).any():
            i = int(np.argmax(np.isinf(feed)))
            raise InputError(f"feed limit is infinite at s = {s[i]:.6g} mm (index {i}); bound it with V_max")
        self.A_max = _check_positive(A_max, "A_max")
        self.J_max = _check_positive(J_max, "J_max")
        self.Ts = _check_positive(Ts, "Ts")
        self.s = s
        self.feed = feed
        self.A_local = self._local(A_local, self.A_max, "A_local")
        self.J_local = self._local(J_local, self.J_max, "J_local")
        if limits is None:
            limits = np.full((len(CONSTRAINTS), s.size), np.inf)
            limits[0] = feed
        self.limits = np.asarray(limits, dtype=float)
        if self.limits.shape != (len(CONSTRAINTS), s.size):
            raise InputError(f"limits must have shape {(len(CONSTRAINTS), s.size)}, got {self.limits.shape}")
        self.active = np.argmin(self.limits, axis=0)
        self.active_axis = dict(active_axis or {})
        self.axis_names = tuple(axis_names)

    def _local(self, values, bound: float, name: str) -> np.ndarray:
        if values is None:
            return np.full(self.s.shape, bound)
        values = np.asarray(values, dtype=float)
        if values.shape != self.s.shape:
            raise InputError(f"{name} must have the shape of s {self.s.shape}, got {values.shape}")
        bad = ~np.isfinite(values) | (values <= 0) | (values > bound * (1 + 1e-12))
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{name}[{i}] = {values[i]!r} must be in (0, {bound!r}]")
        return np.minimum(values, bound)

    @classmethod
    def from_feed(cls, s, feed, A_max: float, J_max: float, Ts: float = 0.001) -> "ConstraintCurve":
        """A curve given directly as feed limits (synthetic cases, or limits computed elsewhere)."""
        return cls(s, feed, A_max, J_max, Ts=Ts)

    @property
    def length(self) -> float:
        """S [mm]."""
        return float(self.s[-1])

    @property
    def reduced(self) -> np.ndarray:
        """(N,) True where A_local < A_max or J_local < J_max."""
        return (self.A_local < self.A_max) | (self.J_local < self.J_max)

    def feed_at(self, s):
        """Linear interpolant of the limit at displacements s [mm]."""
        return np.interp(s, self.s, self.feed)

    def summary(self) -> dict:
        """Share of the path each constraint binds, the lowest limit and where, reduced share."""
        weights = np.empty_like(self.s)           # trapezoid weights: share of length per point
        steps = np.diff(self.s)
        weights[0], weights[-1] = steps[0] / 2, steps[-1] / 2
        weights[1:-1] = (steps[:-1] + steps[1:]) / 2
        share = {name: float(weights[self.active == k].sum() / self.length) for k, name in enumerate(CONSTRAINTS)}
        axes = {}
        for kind, index in self.active_axis.items():
            mask = (self.active == CONSTRAINTS.index(kind)) & (index >= 0)
            counts = {self.axis_names[i]: float(weights[mask & (index == i)].sum() / self.length)
                      for i in range(len(self.axis_names))}
            axes[kind] = {name: value for name, value in counts.items() if value > 0}
        i = int(np.argmin(self.feed))
        return {
            "points": int(self.s.size),
            "length": self.length,
            "active_share": share,
            "active_axis_share": axes,
            "min_feed": float(self.feed[i]),
            "min_feed_at_s": float(self.s[i]),
            "min_feed_constraint": CONSTRAINTS[int(self.active[i])],
            "max_feed": float(self.feed.max()),
            "reduced_share": float(weights[self.reduced].sum() / self.length),
            "A_local_min": float(self.A_local.min()),
            "J_local_min": float(self.J_local.min()),
        }


def _cubic_root(c3: np.ndarray, c1: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """Positive real root of c3 f^3 + c1 f + c0 = 0 (c3, c1 >= 0, c0 < 0), Eq. 4.77.

    The cubic is increasing and convex on f > 0, so it has exactly one positive root, and
    min(cbrt(-c0/c3), -c0/c1) bounds it from above within a factor 1.5: Newton from there
    descends monotonically to it in a few steps. Terms with zero coefficients give inf.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.minimum(np.where(c3 > 0, np.cbrt(-c0 / c3), np.inf), np.where(c1 > 0, -c0 / c1, np.inf))
        finite = np.isfinite(f)
        for _ in range(60):
            g = c3 * f**3 + c1 * f + c0
            slope = 3 * c3 * f**2 + c1
            step = np.where(finite & (slope > 0), g / slope, 0.0)
            f = f - step
            if np.all(np.abs(step) <= 4e-16 * np.abs(f)):
                break
    return f


def _drive_limits(aQs, aQss, aQsss, axes: AxisLimits, A, J):
    """Per-point feed limits of the drives for tangential |s''| <= A, |s'''| <= J (A, J (N,)).

    Returns (velocity, acceleration, jerk) limits (N,) and their binding axes (N,) each.
    """
    v, a, j = axes.velocity, axes.acceleration, axes.jerk
    A = A[:, None]
    J = J[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        vel = np.where(aQs > 0, v / aQs, np.inf)                                       # Eq. 4.56
        room = a - aQs * A
        acc = np.where(room <= 0, 0.0, np.where(aQss > 0, np.sqrt(room / aQss), np.inf))  # Eq. 4.76
    c0 = aQs * J / j - 1.0
    jerk = np.zeros_like(vel)
    ok = c0 < 0
    jerk[ok] = _cubic_root((aQsss / j)[ok], (3.0 * aQss * A / j)[ok], c0[ok])         # Eq. 4.77
    out = []
    for per_axis in (vel, acc, jerk):
        index = np.argmin(per_axis, axis=1)
        value = np.take_along_axis(per_axis, index[:, None], axis=1)[:, 0]
        out.append((value, np.where(np.isfinite(value), index, -1)))
    return out


def _check_shapes(s, Q_s, Q_ss, Q_sss, curvature, n_axes):
    s = np.asarray(s, dtype=float)
    arrays = {}
    for name, value in (("Q_s", Q_s), ("Q_ss", Q_ss), ("Q_sss", Q_sss)):
        value = np.asarray(value, dtype=float)
        if value.shape != (s.size, n_axes):
            raise InputError(f"{name} must have shape (N={s.size}, n_axes={n_axes}), got {value.shape}")
        bad = ~np.isfinite(value)
        if bad.any():
            i, k = np.argwhere(bad)[0]
            raise InputError(f"{name}[{i}, {k}] is {value[i, k]!r} at s = {s[i]:.6g} mm; derivatives must be finite")
        arrays[name] = np.abs(value)
    kappa = np.asarray(curvature, dtype=float)
    if kappa.shape != s.shape:
        raise InputError(f"curvature must have shape (N={s.size},), got {kappa.shape}")
    bad = ~np.isfinite(kappa) | (kappa < 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"curvature[{i}] = {kappa[i]!r} 1/mm at s = {s[i]:.6g} mm must be finite and >= 0")
    return s, arrays["Q_s"], arrays["Q_ss"], arrays["Q_sss"], kappa


def check_tangential_limits(axes: AxisLimits, limits: FeedLimits) -> None:
    """The thesis' assumption under Eq. 4.76: |A_max| (and |J_max|) within every linear drive's limit.

    Rotary axes (unit 'rad') are not comparable with mm/s^2; their share is handled along the
    path through A_local / J_local.
    """
    units = axes.units or ("mm",) * len(axes.names)
    for name, unit, a, j in zip(axes.names, units, axes.acceleration, axes.jerk):
        if unit != "mm":
            continue
        if limits.A_max > a:
            raise LimitError(f"A_max = {limits.A_max:g} mm/s^2 exceeds the acceleration limit of axis {name!r} "
                             f"({a:g} mm/s^2); the constraint curve (Eq. 4.76) needs A_max <= every linear axis' limit")
        if limits.J_max > j:
            raise LimitError(f"J_max = {limits.J_max:g} mm/s^3 exceeds the jerk limit of axis {name!r} "
                             f"({j:g} mm/s^3); the constraint curve (Eq. 4.77) needs J_max <= every linear axis' limit")


def geometric_limits(curvature: np.ndarray, limits: FeedLimits) -> tuple[np.ndarray, np.ndarray]:
    """(curvature rule Eq. 4.69, chord-error limit) [mm/s] for curvature kappa [1/mm]; inf if unset."""
    kappa = np.asarray(curvature, dtype=float)
    if limits.k_star is None:
        curv = np.full(kappa.shape, np.inf)
    else:
        curv = limits.V_max * limits.k_star / (kappa + limits.k_star)                 # Eq. 4.69
    if limits.chord_error is None:
        chord = np.full(kappa.shape, np.inf)
    else:
        ER = limits.chord_error
        with np.errstate(divide="ignore"):
            rho = 1.0 / kappa
        # Half-chord of a circle of radius rho whose sagitta is ER; a circle tighter than ER admits
        # any chord up to its diameter.
        half = np.where(rho > ER, np.sqrt(np.maximum(rho**2 - (rho - ER) ** 2, 0.0)), rho)
        chord = np.where(kappa > 0, 2.0 * half / limits.Ts, np.inf)
    return curv, chord


def drive_constraint_curve(s, Q_s, Q_ss, Q_sss, curvature, axes: AxisLimits, limits: FeedLimits) -> ConstraintCurve:
    """Constraint curve of a toolpath from its axis derivatives in arc length.

    Parameters
    ----------
    s : (N,) displacement grid [mm], s[0] = 0, strictly increasing.
    Q_s, Q_ss, Q_sss : (N, n_axes) dQ/ds, d2Q/ds2, d3Q/ds3 of the axis commands (axis unit per mm^k).
    curvature : (N,) tool-tip path curvature kappa [1/mm] (Eq. 4.68).
    axes : drive limits, same axis order as the columns of Q.
    limits : tangential limits and tolerances.

    Raises LimitError if A_max / J_max exceed a linear axis' limit, InputError on bad arrays.
    """
    check_tangential_limits(axes, limits)
    s, aQs, aQss, aQsss, kappa = _check_shapes(s, Q_s, Q_ss, Q_sss, curvature, len(axes.names))
    n = s.size
    curv, chord = geometric_limits(kappa, limits)
    geometric = np.minimum(np.minimum(curv, chord), limits.V_max)
    zeros = np.zeros(n)
    # Cruise limit: what the drives allow with s'' = s''' = 0 (Eq. 4.56, 4.60, 4.64).
    (vel, _), (acc0, _), (jerk0, _) = _drive_limits(aQs, aQss, aQsss, axes, zeros, zeros)
    cruise = np.minimum.reduce([geometric, vel, acc0, jerk0])
    A_full = np.full(n, limits.A_max)
    J_full = np.full(n, limits.J_max)
    (_, _), (acc, _), (jerk, _) = _drive_limits(aQs, aQss, aQsss, axes, A_full, J_full)
    thesis = np.minimum.reduce([geometric, vel, acc, jerk])
    target = limits.min_feed_fraction * cruise
    short = thesis < target
    sigma = np.ones(n)
    if short.any():
        F = target[short][:, None]
        a, j = axes.acceleration, axes.jerk
        with np.errstate(divide="ignore", invalid="ignore"):
            s_acc = np.where(aQs[short] > 0, (a - aQss[short] * F**2) / (aQs[short] * limits.A_max), np.inf)
            s_jerk = (j - aQsss[short] * F**3) / (3.0 * aQss[short] * F * limits.A_max + aQs[short] * limits.J_max)
            s_jerk = np.where(np.isnan(s_jerk), np.inf, s_jerk)
        sigma[short] = np.clip(np.minimum(s_acc.min(axis=1), s_jerk.min(axis=1)), 0.0, 1.0)
        if np.any(sigma <= 0):
            i = int(np.argmax(sigma <= 0))
            raise LimitError(f"no tangential acceleration keeps the drives within their limits at s = {s[i]:.6g} mm")
    A_local = sigma * limits.A_max
    J_local = sigma * limits.J_max
    (vel, vel_ax), (acc, acc_ax), (jerk, jerk_ax) = _drive_limits(aQs, aQss, aQsss, axes, A_local, J_local)
    table = np.vstack([np.full(n, limits.V_max), vel, acc, jerk, curv, chord])
    feed = table.min(axis=0)
    return ConstraintCurve(s, feed, limits.A_max, limits.J_max, limits=table, A_local=A_local, J_local=J_local,
                           active_axis={"velocity": vel_ax, "acceleration": acc_ax, "jerk": jerk_ax},
                           axis_names=axes.names, Ts=limits.Ts)
