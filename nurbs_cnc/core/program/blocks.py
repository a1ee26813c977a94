"""Program blocks: one programmed move each, in the workpiece frame, as the readers produce them.

    reader (io: G-code, APT/CLDATA, CSV) -> BlockProgram -> segmenter -> Program

A :class:`Block` is what one G0/G1/G2/G3 line or one GOTO (after a CIRCLE record: an arc) asks
of the machine: a tool-tip move from ``start`` to ``end`` [mm] in the workpiece frame, the tool
axis at both ends (None for 3-axis programs), the feed it runs at and where it came from. The
readers have already resolved units, incremental words, parameters, work offsets, the machine's
kinematics (non-TCP A/C words) and the feed mode, so the segmenter needs nothing but blocks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Mapping

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["BLOCK_MOTIONS", "FEED_MODES", "Block", "BlockProgram", "ZERO_LENGTH"]

#: Block motions: G0 / RAPID; G1 / GOTO; G2 (clockwise about the plane normal); G3 / CIRCLE (counterclockwise).
BLOCK_MOTIONS = ("rapid", "linear", "arc_cw", "arc_ccw")
#: How the program gave the feed; ``feed`` is converted to mm/s in every mode.
#: per_minute: G94 / FEDRAT MMPM|IPM; inverse_time: G93 (F = 1 / block time in minutes);
#: per_revolution: G95 / FEDRAT MMPR|IPR (times the spindle speed).
FEED_MODES = ("per_minute", "inverse_time", "per_revolution")
#: A block that moves the tool tip less than this [mm] and turns the tool axis less than
#: ZERO_TURN [rad] does not move the machine.
ZERO_LENGTH = 1e-9
ZERO_TURN = 1e-9
#: No machine position lies beyond this [mm] (1 km) and no feed above it [mm/s]: a word that
#: large is a typo or a corrupt file, and refused.
MAX_COORDINATE = 1e6
MAX_FEED = 1e6


def _vector(value, name: str, where: str, unit: bool = False) -> np.ndarray | None:
    if value is None:
        return None
    v = np.array(value, dtype=float)
    if v.shape != (3,) or not (math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])):
        raise InputError(f"{where}: {name} must be 3 finite numbers, got {value!r}")
    if not unit and max(abs(v[0]), abs(v[1]), abs(v[2])) > MAX_COORDINATE:
        raise InputError(f"{where}: {name} {v.tolist()} lies more than {MAX_COORDINATE:g} mm from the origin; "
                         f"no machine reaches that far (a typo, or the wrong units?)")
    if unit:
        norm = math.sqrt(float(v @ v))
        if norm <= 1e-12:
            raise InputError(f"{where}: {name} {v.tolist()} is the zero vector; it needs a direction")
        v = v / norm
    v.setflags(write=False)
    return v


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two unit vectors [rad], accurate near 0 and pi."""
    return float(2.0 * math.atan2(np.linalg.norm(a - b), np.linalg.norm(a + b)))


@dataclass(frozen=True, eq=False)
class Block:
    """One programmed move.

    Attributes
    ----------
    motion : 'rapid', 'linear', 'arc_cw' or 'arc_ccw'
    start, end : ndarray, shape (3,)
        Tool tip at the start and end of the move, workpiece frame, mm.
    axis_start, axis_end : ndarray, shape (3,), or None
        Unit tool axis (tip -> holder) at both ends; None for a 3-axis program.
    centre : ndarray, shape (3,), or None
        Arc centre (arcs only), in the plane through ``start`` normal to ``normal``, mm.
    normal : ndarray, shape (3,), or None
        Unit normal of the arc plane (G17: +Z, G18: +Y, G19: +X of the program frame);
        ``arc_ccw`` turns positively (right-handed) about it, ``arc_cw`` negatively.
    turns : int
        Full turns beyond the first (LinuxCNC's P word less one): an arc whose ``end`` equals
        its ``start`` is a full circle and sweeps 2 pi (turns + 1).
    feed : float or None
        Programmed feed of the tool tip [mm/s] (> 0), converted from the feed mode; None for
        rapids and for feed moves the program gave no feed for.
    feed_mode : str
        One of :data:`FEED_MODES`.
    duration : float or None
        Block time [s] an inverse-time (G93) block asks for; None otherwise.
    tool : int or None
        Tool in the spindle (M6 / LOADTL / a new TOOL PATH tool).
    spindle : float or None
        Spindle speed [rev/min], negative counterclockwise (M4), 0 stopped (M5); None: never set.
    stop_before : str
        Non-empty when the program stops before this block (M0, M1, G4 dwell, OPSTOP, ...): why.
    blend : float or None
        The path blending mode the block was programmed in (RS274NGC, modal): G64 P<tol> gives
        the tolerance [mm] within which the corner at the block's end may be rounded, 0 a G64
        without a P (LinuxCNC: no bound); None: exact stop (G61, G61.1) or no blending word.
    line : int
        1-based source line of the block (the first line of a continued APT statement).
    text : str
        The block's source text, for messages.
    """

    motion: str
    start: np.ndarray
    end: np.ndarray
    axis_start: np.ndarray | None = None
    axis_end: np.ndarray | None = None
    centre: np.ndarray | None = None
    normal: np.ndarray | None = None
    turns: int = 0
    feed: float | None = None
    feed_mode: str = "per_minute"
    duration: float | None = None
    tool: int | None = None
    spindle: float | None = None
    stop_before: str = ""
    blend: float | None = None
    line: int = 0
    text: str = ""

    def __post_init__(self):
        where = f"line {self.line}"
        if self.motion not in BLOCK_MOTIONS:
            raise InputError(f"{where}: block motion must be one of {', '.join(BLOCK_MOTIONS)}, got {self.motion!r}")
        if self.feed_mode not in FEED_MODES:
            raise InputError(f"{where}: feed mode must be one of {', '.join(FEED_MODES)}, got {self.feed_mode!r}")
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("start", _vector(self.start, "start", where))
        set_("end", _vector(self.end, "end", where))
        if (self.axis_start is None) != (self.axis_end is None):
            raise InputError(f"{where}: give the tool axis at both ends of a block or at neither")
        set_("axis_start", _vector(self.axis_start, "axis_start", where, unit=True))
        set_("axis_end", _vector(self.axis_end, "axis_end", where, unit=True))
        if self.is_arc:
            if self.centre is None or self.normal is None:
                raise InputError(f"{where}: an arc needs a centre and a plane normal")
            set_("centre", _vector(self.centre, "centre", where))
            set_("normal", _vector(self.normal, "normal", where, unit=True))
            if not (isinstance(self.turns, (int, np.integer)) and 0 <= self.turns <= 1000):
                raise InputError(f"{where}: arc turns must be an integer in [0, 1000], got {self.turns!r}")
            offset = self.start - self.centre
            if abs(float(offset @ self.normal)) > 1e-6 * max(1.0, float(np.linalg.norm(offset))):
                raise InputError(f"{where}: the arc centre is not in the plane of the arc's start")
            if self.radius <= ZERO_LENGTH:
                raise InputError(f"{where}: arc of zero radius (the centre is the start point)")
        elif self.centre is not None or self.normal is not None:
            raise InputError(f"{where}: only arcs have a centre and a plane normal")
        if self.feed is not None and not (math.isfinite(self.feed) and 0 < self.feed <= MAX_FEED):
            raise InputError(f"{where}: feed must be a number in (0, {MAX_FEED:g}] mm/s, got {self.feed!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(f"{where}: block time must be a finite number > 0 [s], got {self.duration!r}")
        if self.blend is not None and not (math.isfinite(self.blend) and 0.0 <= self.blend <= MAX_COORDINATE):
            raise InputError(f"{where}: the blending tolerance must be a number >= 0 [mm], got {self.blend!r}")

    # -- what the move is --------------------------------------------------------------------
    @property
    def is_arc(self) -> bool:
        return self.motion in ("arc_cw", "arc_ccw")

    @property
    def has_axis(self) -> bool:
        return self.axis_start is not None

    @cached_property
    def radius(self) -> float:
        """Arc radius at the start, mm."""
        return float(np.linalg.norm(self.start - self.centre))

    @cached_property
    def rise(self) -> float:
        """Helical rise of an arc: the end's displacement along the normal, mm (0: planar)."""
        return float((self.end - self.start) @ self.normal)

    @cached_property
    def sweep(self) -> float:
        """Signed angle an arc turns about ``normal`` [rad]: > 0 for arc_ccw, < 0 for arc_cw;
        a full circle (end over start) sweeps 2 pi (turns + 1)."""
        e1 = self.start - self.centre
        e2 = np.cross(self.normal, e1)
        chord = self.end - self.centre
        angle = math.atan2(float(chord @ e2), float(chord @ e1))  # in (-pi, pi], ccw about normal
        if self.motion == "arc_ccw":
            angle = angle if angle > 1e-12 else angle + 2.0 * math.pi
            return angle + 2.0 * math.pi * self.turns
        angle = angle if angle < -1e-12 else angle - 2.0 * math.pi
        return angle - 2.0 * math.pi * self.turns

    @property
    def pitch(self) -> float:
        """Helix pitch [mm per turn] of an arc (0 for a planar arc)."""
        return self.rise * 2.0 * math.pi / abs(self.sweep)

    @cached_property
    def length(self) -> float:
        """Tool-tip path length, mm (a helix: sqrt((R phi)^2 + rise^2))."""
        if self.is_arc:
            return math.hypot(self.radius * self.sweep, self.rise)
        d = self.end - self.start
        return math.sqrt(float(d @ d))

    @cached_property
    def axis_turn(self) -> float:
        """Angle the tool axis turns over the block [rad] (0 for 3-axis blocks)."""
        return 0.0 if self.axis_start is None else _angle(self.axis_start, self.axis_end)

    @property
    def is_zero(self) -> bool:
        """True when the block moves neither the tool tip nor the tool axis."""
        return self.length <= ZERO_LENGTH and self.axis_turn <= ZERO_TURN

    @cached_property
    def _tangents(self) -> tuple[np.ndarray, np.ndarray]:
        return self._compute_tangents()

    def tangents(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit tool-tip directions at the start and at the end of the move."""
        return self._tangents

    def _compute_tangents(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.is_arc:
            d = self.end - self.start
            d = d / np.linalg.norm(d)
            return d, d
        sign = 1.0 if self.motion == "arc_ccw" else -1.0
        phi = self.sweep
        rise_rate = self.rise / abs(phi)  # mm of rise per rad
        e1 = (self.start - self.centre) / self.radius
        e2 = np.cross(self.normal, e1)

        def at(theta):
            d = self.radius * sign * (-math.sin(theta) * e1 + math.cos(theta) * e2) + rise_rate * self.normal
            return d / np.linalg.norm(d)

        return at(0.0), at(phi)

    def where(self, source: str = "") -> str:
        """'file:line' for messages."""
        return f"{source}:{self.line}" if source else f"line {self.line}"


@dataclass(frozen=True, eq=False)
class BlockProgram:
    """What a reader made of a program file: its blocks in order and what it noticed.

    Attributes
    ----------
    blocks : tuple of Block
        Every move, zero-length ones already dropped (with a warning).
    source : str
        The file (or name) read, for messages.
    format : str
        'gcode', 'apt' or 'csv'.
    source_units : str
        'mm' or 'inch': the units the program was written in (blocks are always mm).
    warnings : tuple of str
        'file:line: ...' notes on words ignored because they cannot move the tool.
    tolerances : mapping
        What the program says about its own accuracy [mm] ('intol', 'outtol' of APT,
        'blend' of G64 P), for the segmenter's defaults.
    five_axis : bool
        True when the program gives tool axes (every block then has them).
    start_line : int
        The source line that put the tool where the first block starts (0: the first block's).
    """

    blocks: tuple[Block, ...]
    source: str = ""
    format: str = ""
    source_units: str = "mm"
    warnings: tuple[str, ...] = ()
    tolerances: Mapping[str, float] = field(default_factory=dict)
    five_axis: bool = False
    start_line: int = 0

    def __post_init__(self):
        blocks = tuple(self.blocks)
        if not blocks:
            raise InputError(f"{self.source or 'program'}: no moves found")
        for b in blocks:
            if not isinstance(b, Block):
                raise InputError(f"{self.source or 'program'}: blocks must be Block objects, got {type(b).__name__}")
            if b.has_axis != blocks[0].has_axis:
                raise InputError(f"{b.where(self.source)}: some blocks have a tool axis and others not")
        for a, b in zip(blocks[:-1], blocks[1:]):
            gap = float(np.linalg.norm(a.end - b.start))
            if gap > 1e-6:
                raise InputError(f"{b.where(self.source)}: the block starts {gap:.6g} mm from where the block "
                                 f"of line {a.line} ended")
            if a.has_axis and _angle(a.axis_end, b.axis_start) > 1e-9:
                raise InputError(f"{b.where(self.source)}: the block starts with a tool axis "
                                 f"{_angle(a.axis_end, b.axis_start):.3g} rad from the one the block of line "
                                 f"{a.line} ended with")
        object.__setattr__(self, "blocks", blocks)
        object.__setattr__(self, "warnings", tuple(self.warnings))
        object.__setattr__(self, "tolerances", dict(self.tolerances))
        object.__setattr__(self, "five_axis", blocks[0].has_axis)

    def __len__(self) -> int:
        return len(self.blocks)

    def points(self) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Block end points as CL data: positions (N + 1, 3) [mm] (the first block's start, then
        every end), tool axes (N + 1, 3) or None, and the source line of each point."""
        P = np.array([self.blocks[0].start] + [b.end for b in self.blocks])
        O = None
        if self.five_axis:
            O = np.array([self.blocks[0].axis_start] + [b.axis_end for b in self.blocks])
        lines = np.array([self.start_line or self.blocks[0].line] + [b.line for b in self.blocks], dtype=int)
        return P, O, lines
