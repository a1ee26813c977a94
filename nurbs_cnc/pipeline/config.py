"""The settings of one run, shared by the offline chain, the nodes' parameters and the launcher."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

from nurbs_cnc.core.errors import InputError

BRANCHES = ("auto", "positive", "negative")
PROFILES = ("limited-jerk", "smooth")


def _positive(value, name: str, optional: bool = False):
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise InputError(f"run config: {name} must be a finite number > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class RunConfig:
    """Everything a run needs besides the toolpath.

    machine : machine name (config/machines/NAME.yaml) or path.
    controller : controller type (see nurbs_cnc.core.control.factory) or a spec mapping; None =
        the machine's default. feedforward : 'none' | 'velocity' | 'acceleration' |
        'velocity_acceleration' (true = the last); None keeps the machine's setting.
    branch : A/C branch of the inverse kinematics ('auto', 'positive', 'negative'); the thesis'
        spiral runs on A <= 0, i.e. 'negative' (config/params/spiral_5axis.yaml).
    settle_time : s the end pose is held after the feed profile ends (the servos settle) [s].
    v_max, a_max, j_max : tangential feed limits [mm/s, mm/s^2, mm/s^3]; chord_error [mm] and
        k_star [1/mm] (Eq. 4.69) are optional geometric limits; profile : transition shape.
    thesis_curve : schedule against the thesis' constraint curve alone (transitions always at
        A_max, J_max; Eq. 4.76-4.77), not the scale ladder (nurbs_cnc.core.feed.constraints).
    eps_mse : FCP tolerance (Eq. 4.17), used when the toolpath has no feed_correction section.
    quantize : encoder quantization on; check_strokes : stroke violations are errors.
    """

    machine: str = "five_axis_trt"
    controller: Any = None
    feedforward: Any = None
    branch: str = "auto"
    settle_time: float = 0.2
    v_max: float = 200.0
    a_max: float = 1000.0
    j_max: float = 1.0e4
    chord_error: float | None = None
    k_star: float | None = None
    profile: str = "limited-jerk"
    thesis_curve: bool = False
    eps_mse: float = 1e-12
    quantize: bool = True
    check_strokes: bool = True
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.branch not in BRANCHES:
            raise InputError(f"run config: branch must be one of {', '.join(BRANCHES)}, got {self.branch!r}")
        if self.profile not in PROFILES:
            raise InputError(f"run config: profile must be one of {', '.join(PROFILES)}, got {self.profile!r}")
        if isinstance(self.settle_time, bool) or not isinstance(self.settle_time, (int, float)) \
                or not math.isfinite(self.settle_time) or self.settle_time < 0:
            raise InputError(f"run config: settle_time must be a finite number >= 0 [s], got {self.settle_time!r}")
        for name in ("v_max", "a_max", "j_max", "eps_mse"):
            object.__setattr__(self, name, _positive(getattr(self, name), name))
        for name in ("chord_error", "k_star"):
            object.__setattr__(self, name, _positive(getattr(self, name), name, optional=True))
        for name in ("thesis_curve", "quantize", "check_strokes"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"run config: {name} must be true or false, got {getattr(self, name)!r}")

    def controller_spec(self) -> dict | None:
        """The spec for nurbs_cnc.core.control.build_axes: type and the feedforward override."""
        spec = self.controller
        if spec is None and self.feedforward is None:
            return None
        spec = {"type": spec} if isinstance(spec, str) else dict(spec or {})
        if self.feedforward is not None:
            spec["feedforward"] = self.feedforward
        return spec

    def to_dict(self) -> dict:
        out = asdict(self)
        out["extra"] = dict(self.extra)
        return out

    @classmethod
    def from_mapping(cls, raw: Mapping[str, Any]) -> "RunConfig":
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(raw) - known)
        if unknown:
            raise InputError(f"run config: unknown key {unknown[0]!r}; accepted: {', '.join(sorted(known))}")
        return cls(**dict(raw))
