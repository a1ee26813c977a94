"""The time series of one run, aligned on the sample index k (t_k = k Ts).

Both sources of a run fill the same container: a recorded bag (:mod:`.extract`) and the offline
pipeline (:meth:`RunData.from_offline`), so one set of metric functions scores both.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.machine import Machine, load_machine
from nurbs_cnc.io.feed_document import FeedDocument
from nurbs_cnc.pipeline.config import RunConfig
from nurbs_cnc.pipeline.program import feed_limits

__all__ = ["Coverage", "DiagnosticEvent", "RunData"]


@dataclass(frozen=True)
class Coverage:
    """How much of the run the data hold.

    complete : the bag file was finished (summary written); False for a killed recorder.
    samples : contiguous samples k = 0..samples-1 present in every stream used.
    expected_samples : samples the run was to have (run state, else the feed profile's motion
        samples, a lower bound), None when nothing says.
    bytes_read / file_bytes : the readable part of the storage file and its size [B].
    damage : why reading stopped early (None for a complete file).
    gaps : (stream, first missing k) for streams with holes inside the common range.
    """

    complete: bool = True
    samples: int = 0
    expected_samples: int | None = None
    expected_is_lower_bound: bool = False
    bytes_read: int | None = None
    file_bytes: int | None = None
    damage: str | None = None
    gaps: tuple[tuple[str, int], ...] = ()

    @property
    def sample_fraction(self) -> float | None:
        """samples / expected_samples (at most 1), None when the expected count is unknown."""
        if not self.expected_samples:
            return None
        return min(1.0, self.samples / self.expected_samples)

    @property
    def byte_fraction(self) -> float | None:
        if not self.file_bytes or self.bytes_read is None:
            return None
        return self.bytes_read / self.file_bytes

    def to_dict(self) -> dict:
        return {"complete": self.complete, "samples": self.samples, "expected_samples": self.expected_samples,
                "expected_is_lower_bound": self.expected_is_lower_bound, "sample_fraction": self.sample_fraction,
                "bytes_read": self.bytes_read, "file_bytes": self.file_bytes, "byte_fraction": self.byte_fraction,
                "damage": self.damage, "gaps": [list(g) for g in self.gaps]}


@dataclass(frozen=True)
class DiagnosticEvent:
    """One DiagnosticStatus: ``t`` its array's stamp [s], ``level`` 0 OK, 1 WARN, 2 ERROR, 3 STALE."""

    t: float
    level: int
    name: str
    message: str
    values: dict

    def to_dict(self) -> dict:
        return {"t": self.t, "level": self.level, "name": self.name, "message": self.message,
                "values": dict(self.values)}


@dataclass(frozen=True)
class RunData:
    """Arrays (N, ...) of one run, sample k at ``time[k] = k Ts``; axes in ``machine.axis_names`` order.

    axis_reference(_velocity, _acceleration) : IK output and its feedforward derivatives
        [mm or rad, /s, /s^2] (N, n).
    actual : true axis positions (N, n); ``actual_source`` says where they come from: 'plant'
        (offline), 'tool_state' (inverse kinematics of the recorded tool state, checked against
        the encoders) or 'encoder' (quantized joint_states positions).
    measured : encoder positions the servos saw (N, n) or None.
    effort : DAC output held over [t_k, t_k+1) [V] (N, n).
    tool_reference / tool_reference_axis : commanded tool tip [mm] and unit tool axis (N, 3).
    tool_position / tool_axis : forward kinematics of the actual axes (N, 3).
    s : commanded displacement s(t_k) [mm] (N,) or None (no feed profile).
    wall_time : receive time of each sample's joint state [s] (N,) or None (offline).
    segment : index of the part-program segment each sample is in (N,) int, or None (a single
        toolpath, or a bag that does not say).
    toolpath, feed : the run's ToolpathDocument (a ProgramDocument for a part program) /
        FeedDocument, when known.
    run_states : node -> its last run-state document; diagnostics : the /diagnostics statuses.
    coverage : how much of the run the arrays hold; source : where they come from; config :
    the run configuration when known; notes : caveats of the extraction.
    """

    machine: Machine
    time: np.ndarray
    axis_reference: np.ndarray
    axis_reference_velocity: np.ndarray
    axis_reference_acceleration: np.ndarray
    actual: np.ndarray
    effort: np.ndarray
    tool_reference: np.ndarray
    tool_reference_axis: np.ndarray
    tool_position: np.ndarray
    tool_axis: np.ndarray
    actual_source: str = "plant"
    measured: np.ndarray | None = None
    s: np.ndarray | None = None
    wall_time: np.ndarray | None = None
    segment: np.ndarray | None = None
    toolpath: Any = None
    feed: Any = None
    run_states: dict = field(default_factory=dict)
    diagnostics: tuple[DiagnosticEvent, ...] = ()
    coverage: Coverage = field(default_factory=Coverage)
    source: str = ""
    config: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        n_axes = len(self.machine.axis_names)
        N = np.asarray(self.time).shape[0]
        shapes = {"axis_reference": (N, n_axes), "axis_reference_velocity": (N, n_axes),
                  "axis_reference_acceleration": (N, n_axes), "actual": (N, n_axes), "effort": (N, n_axes),
                  "tool_reference": (N, 3), "tool_reference_axis": (N, 3), "tool_position": (N, 3),
                  "tool_axis": (N, 3), "measured": (N, n_axes), "s": (N,), "wall_time": (N,)}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if value is None:
                continue
            value = np.asarray(value, dtype=float)
            if value.shape != shape:
                raise InputError(f"run data: {name} must have shape {shape} (N samples, "
                                 f"axes {self.machine.axis_names}), got {value.shape}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "time", np.asarray(self.time, dtype=float))
        if self.segment is not None:
            segment = np.asarray(self.segment)
            if segment.shape != (N,) or not np.issubdtype(segment.dtype, np.integer):
                raise InputError(f"run data: segment must be ({N},) integers, got {segment.shape} {segment.dtype}")
            object.__setattr__(self, "segment", segment)

    @property
    def program(self):
        """The part program (core.program.Program) of a program run, else None."""
        return getattr(self.toolpath, "program", None)

    @property
    def n_samples(self) -> int:
        return int(self.time.shape[0])

    @property
    def sample_time(self) -> float:
        return self.machine.sample_time

    @property
    def axis_names(self) -> tuple[str, ...]:
        return self.machine.axis_names

    @classmethod
    def from_offline(cls, result, program=None) -> "RunData":
        """From an :class:`nurbs_cnc.pipeline.OfflineResult` (and its RunProgram, for the
        documents and the machine); the machine comes from ``result.config`` otherwise."""
        if program is not None and hasattr(program, "feed"):            # a PartProgramRun
            machine, toolpath, feed = program.machine, program.document, program.feed
        elif program is not None:
            machine, toolpath = program.machine, program.toolpath
            limits = feed_limits(machine, RunConfig.from_mapping(result.config)).to_dict() if result.config else None
            feed = FeedDocument(profile=program.profile, schedule=program.schedule or None, limits=limits,
                                source={"id": str(toolpath.source.get("id", "unnamed")), "machine": machine.name})
        else:
            machine, toolpath, feed = load_machine(result.config["machine"]), None, None
        return cls(machine=machine, time=result.time, axis_reference=result.axis_reference,
                   axis_reference_velocity=result.axis_reference_velocity,
                   axis_reference_acceleration=result.axis_reference_acceleration, actual=result.actual,
                   effort=result.effort, tool_reference=result.tool_reference,
                   tool_reference_axis=result.tool_reference_axis, tool_position=result.tool_position,
                   tool_axis=result.tool_axis, actual_source="plant", measured=result.measured, s=result.s,
                   segment=result.series.get("segment"), toolpath=toolpath, feed=feed, coverage=Coverage(samples=int(result.time.size),
                                                                   expected_samples=int(result.time.size)),
                   source="offline pipeline", config=dict(result.config))
