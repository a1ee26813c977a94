"""The tangential limits of one schedule (:class:`FeedLimits`) and the run settings that set them.

Light on purpose (no numpy): the settings are declared here (nurbs_cnc.core.settings), and every
node declares its parameters from them at start-up, before it imports what its requests need.
:mod:`nurbs_cnc.core.feed.constraints` turns the limits into the constraint curve.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.machine import DEFAULT_SAMPLE_TIME
from nurbs_cnc.core.settings import CommandDefault, Setting

__all__ = ["A_MAX", "CHORD_ERROR", "CURVE_STEP", "DEFAULT_SCALES", "J_MAX", "K_STAR", "PROFILE", "SHAPES",
           "THESIS_CURVE", "TS", "V_MAX", "FeedLimits", "check_positive", "check_scales"]

#: Transition shapes: the thesis' limited jerk, and jerk-continuous (nurbs_cnc.core.feed.limited_jerk).
SHAPES = ("limited-jerk", "smooth")
# Scale ladder: steps of about 1/sqrt(2) from the thesis' full A_max, J_max down to cruise only.
DEFAULT_SCALES = (1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.12, 0.08, 0.05, 0.0)


def check_positive(value, name: str, optional: bool = False) -> float | None:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return value


def check_scales(scales) -> tuple[float, ...]:
    """Validate a transition-scale ladder: strictly decreasing values in [0, 1], the first > 0."""
    try:
        values = tuple(float(x) for x in scales)
    except (TypeError, ValueError):
        raise InputError(f"scales must be a sequence of numbers in [0, 1], got {scales!r}") from None
    if not values:
        raise InputError("scales must not be empty")
    if not all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in values):
        raise InputError(f"scales must lie in [0, 1], got {values!r}")
    if any(b >= a for a, b in zip(values, values[1:])):
        raise InputError(f"scales must decrease strictly, got {values!r}")
    if values[0] == 0.0:
        raise InputError("scales need a value > 0: transitions must be able to accelerate")
    return values


# The schedule's settings (nurbs_cnc.core.settings). One rule for the tangential limits, the same
# in every command and node: a limit left unset comes from the machine, so that a default can
# never ask more than the drives give (the slowest linear drive's velocity; half its acceleration
# and jerk, the thesis' choice for the fan). V_max is the feed of the moves that program none
# and the cap on every programmed feed (F word): the machinist's F word is the feed.
_TABLE_4_1 = "the set-up of thesis Table 4.1, which the study reproduces"
V_MAX = Setting("v_max", float, None, "feed limit V_max: the feed of moves without a programmed feed, and the cap "
                "on every programmed feed", unit="mm/s", low=0.0, low_open=True, unset=0.0,
                unset_means="the slowest linear drive's velocity", aliases=("--vmax",))
A_MAX = Setting("a_max", float, None, "tangential acceleration limit A_max (Eq. 4.76)", unit="mm/s^2", low=0.0,
                low_open=True, unset=0.0, unset_means="half the slowest linear drive's acceleration",
                aliases=("--amax",), commands={"interpolate": CommandDefault(4905.0, _TABLE_4_1)})
J_MAX = Setting("j_max", float, None, "tangential jerk limit J_max (Eq. 4.77)", unit="mm/s^3", low=0.0,
                low_open=True, unset=0.0, unset_means="half the slowest linear drive's jerk",
                aliases=("--jmax",), commands={"interpolate": CommandDefault(5.0e4, _TABLE_4_1)})
CHORD_ERROR = Setting("chord_error", float, None, "chord error limit ER at the sample time (Eq. 4.70)", unit="mm",
                      low=0.0, low_open=True, unset=0.0, unset_means="no chord limit")
K_STAR = Setting("k_star", float, None, "curvature rule: the feed halves at curvature k* (Eq. 4.69)", unit="1/mm",
                 low=0.0, low_open=True, unset=0.0, unset_means="no curvature rule", aliases=("--kstar",))
TS = Setting("ts", float, DEFAULT_SAMPLE_TIME, "interpolation period Ts", unit="s", low=0.0, low_open=True, live=False,
             commands={"schedule": CommandDefault(None, "the machine's sample time: the profile is for that machine")})
THESIS_CURVE = Setting("thesis_curve", bool, False, "schedule against the thesis' constraint curve alone "
                       "(transitions always at A_max, J_max; Eq. 4.76-4.77), not the scale ladder")
PROFILE = Setting("profile", str, "limited-jerk", "feed transition shape: the thesis' limited jerk, or "
                  "jerk-continuous (its future work)", choices=SHAPES)
CURVE_STEP = Setting("curve_step", float, 0.1, "grid step of the constraint curve, refined where a limit changes "
                     "fast (a coarser grid plans faster)", unit="mm", low=0.0, low_open=True, aliases=("--step",))


@dataclass(frozen=True)
class FeedLimits:
    """Tangential limits and geometric tolerances of one schedule.

    V_max [mm/s], A_max [mm/s^2], J_max [mm/s^3]; chord_error ER [mm] (None: no chord
    constraint); Ts [s] the interpolation period; k_star [1/mm] of Eq. 4.69 (None: no curvature
    rule; the thesis' 'feed halves at curvature 2 1/mm' is k_star = 2); scales: the transition
    scale ladder (nurbs_cnc.core.feed.constraints; (1.0,) is the thesis' curve alone);
    auto_scales: extend the ladder below its last positive scale where the drives need it
    (False: refuse such a path and say where). :meth:`for_machine` fills unset limits from a
    machine's drives.
    """

    V_max: float = V_MAX.field(required=True)
    A_max: float = A_MAX.field(required=True)
    J_max: float = J_MAX.field(required=True)
    chord_error: float | None = CHORD_ERROR.field()
    Ts: float = TS.field()
    k_star: float | None = K_STAR.field()
    scales: tuple[float, ...] = DEFAULT_SCALES
    auto_scales: bool = True

    def __post_init__(self):
        for name in ("V_max", "A_max", "J_max", "Ts"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        for name in ("chord_error", "k_star"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name, optional=True))
        object.__setattr__(self, "scales", check_scales(self.scales))
        # numpy's bool_ is no bool subclass; named, not imported: this module stays without numpy
        if not isinstance(self.auto_scales, bool) and type(self.auto_scales).__name__ != "bool_":
            raise InputError(f"auto_scales must be true or false, got {self.auto_scales!r}")
        object.__setattr__(self, "auto_scales", bool(self.auto_scales))

    @classmethod
    def for_machine(cls, machine, v_max=None, a_max=None, j_max=None, chord_error=None, k_star=None,
                    thesis_curve: bool = False, ts=None) -> "FeedLimits":
        """The limits of a schedule on ``machine`` (a nurbs_cnc.core.machine.Machine): the
        unset tangential limits from its slowest linear drive (V_MAX, A_MAX, J_MAX above), Ts
        its sample time unless given; ``thesis_curve`` keeps the thesis' curve alone."""
        linear = [axis for axis in machine.axes if axis.unit == "mm"]
        if not linear and None in (v_max, a_max, j_max):
            raise InputError(f"machine {machine.name!r} has no linear axis to take unset v_max / a_max / j_max from")
        if v_max is None:
            v_max = min(a.velocity for a in linear)
        if a_max is None:
            a_max = 0.5 * min(a.acceleration for a in linear)
        if j_max is None:
            j_max = 0.5 * min(a.jerk for a in linear)
        return cls(V_max=v_max, A_max=a_max, J_max=j_max, chord_error=chord_error,
                   Ts=machine.sample_time if ts is None else ts, k_star=k_star,
                   scales=(1.0,) if thesis_curve else DEFAULT_SCALES)

    def to_dict(self) -> dict:
        return {"V_max": self.V_max, "A_max": self.A_max, "J_max": self.J_max, "chord_error": self.chord_error,
                "Ts": self.Ts, "k_star": self.k_star, "scales": list(self.scales),
                "auto_scales": self.auto_scales}
