"""The versioned JSON feed-profile document (``feed_profile`` topic, ``nurbs-cnc schedule -o``).

One document carries one scheduled feed profile s(t) (:class:`FeedProfile`) with the limits it was
planned under, its status and a constraint summary, and the toolpath / machine it belongs to.

Schema, version 1::

    {"format": "nurbs_cnc.feed_profile", "version": 1,
     "units": {"length": "mm", "time": "s"},
     "duration": T, "length": S,
     "profile": {"shape": "limited-jerk" | "smooth", "duration": T, "length": S,
                 "breaks": [t_0 = 0, ..., t_M = T],
                 "coefficients": [[c_0, ..., c_5], ...],   # s(t) = sum_k c_k (t - t_i)^k on piece i
                 "segments": [{"kind": "accel" | "cruise" | "decel", "t0", "t1", "s0", "s1",
                               "f0", "f1", "A", "J"}, ...]},
     "status": "ok" | "limited_by_drives",
     "limits": {"V_max", "A_max", "J_max", "chord_error", "Ts", "k_star", "scales"} | null,
     "schedule": {...planner summary and constraint summary...} | null,
     "source": {"id": str, "toolpath": str, "machine": str, ...}, "extra": {}}

Before t = 0 the tool rests at s = 0, from t = T on at s = S. Floats are written with ``repr``
(Python's json), so they round-trip bit for bit; NaN and infinity are rejected both ways.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed.profile import FeedProfile
from nurbs_cnc.io.json_files import first_nonfinite, load_json, read_document, write_text_atomic

FORMAT = "nurbs_cnc.feed_profile"
VERSION = 1
UNITS = {"length": "mm", "time": "s"}


def _section(value, name: str) -> dict | None:
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise InputError(f"feed profile document: {name} must be an object or null, got {type(value).__name__}")
    return json.loads(json.dumps(dict(value), default=_plain))


def _plain(value):
    """numpy scalars and arrays as plain JSON values."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


@dataclass(frozen=True)
class FeedDocument:
    """A feed profile with its provenance; see the module docstring for the schema."""

    profile: FeedProfile
    status: str = "ok"
    limits: dict | None = None
    schedule: dict | None = None
    source: dict = field(default_factory=lambda: {"id": "unnamed"})
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.profile, FeedProfile):
            raise InputError(f"feed profile document needs a FeedProfile, got {type(self.profile).__name__}")
        if not isinstance(self.status, str) or not self.status:
            raise InputError(f"feed profile document: status must be a non-empty string, got {self.status!r}")
        for name in ("limits", "schedule"):
            object.__setattr__(self, name, _section(getattr(self, name), name))
        source = _section(self.source, "source") or {}
        if not isinstance(source.get("id", "unnamed"), str):
            raise InputError(f"feed profile document: source.id must be a string, got {source.get('id')!r}")
        source.setdefault("id", "unnamed")
        object.__setattr__(self, "source", source)
        object.__setattr__(self, "extra", _section(self.extra, "extra") or {})

    @classmethod
    def from_result(cls, result, limits=None, source: Mapping | str | None = None, extra=None) -> "FeedDocument":
        """From a :class:`ScheduleResult` and the :class:`FeedLimits` it was planned with."""
        if isinstance(source, str):
            source = {"id": source}
        return cls(profile=result.profile, status=result.status.value,
                   limits=None if limits is None else limits.to_dict(), schedule=result.summary(),
                   source=dict(source or {"id": "unnamed"}), extra=dict(extra or {}))

    @property
    def duration(self) -> float:
        return self.profile.duration

    @property
    def length(self) -> float:
        return self.profile.length

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "units": dict(UNITS), "duration": self.profile.duration,
                "length": self.profile.length, "profile": self.profile.to_dict(), "status": self.status,
                "limits": self.limits, "schedule": self.schedule, "source": self.source, "extra": self.extra}

    @classmethod
    def from_dict(cls, data: Mapping) -> "FeedDocument":
        if not isinstance(data, Mapping):
            raise InputError(f"feed profile document must be a JSON object, got {type(data).__name__}")
        if data.get("format") != FORMAT:
            raise InputError(f"not a feed profile document: format is {data.get('format')!r}, expected {FORMAT!r}")
        if data.get("version") != VERSION:
            raise InputError(f"feed profile document version {data.get('version')!r} is not supported "
                             f"(this build reads version {VERSION})")
        units = data.get("units", UNITS)
        if units != UNITS:
            raise InputError(f"feed profile document units must be {UNITS}, got {units!r}")
        profile = FeedProfile.from_dict(data.get("profile"), "profile")
        for key, value in (("duration", profile.duration), ("length", profile.length)):
            if key in data and data[key] != value:
                raise InputError(f"feed profile document: {key} {data[key]!r} does not match the profile's {value!r}")
        return cls(profile=profile, status=data.get("status", "ok"), limits=data.get("limits"),
                   schedule=data.get("schedule"), source=data.get("source") or {"id": "unnamed"},
                   extra=data.get("extra") or {})

    def to_json(self, indent: int | None = None) -> str:
        """The document as JSON text (exact float round trip; NaN/inf never written)."""
        data = self.to_dict()
        where = first_nonfinite(data, "document")
        if where:
            raise InputError(f"feed profile document: {where} is not finite")
        return json.dumps(data, allow_nan=False, indent=indent, default=_plain)

    @classmethod
    def from_json(cls, text: str | bytes) -> "FeedDocument":
        return cls.from_dict(load_json(text, "feed profile document"))

    def to_file(self, path: str | os.PathLike) -> Path:
        """Write atomically (see :func:`nurbs_cnc.io.json_files.write_text_atomic`)."""
        return write_text_atomic(path, self.to_json())

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "FeedDocument":
        return read_document(path, "feed profile", cls.from_json)
