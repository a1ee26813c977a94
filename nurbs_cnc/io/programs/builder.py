"""Tool poses -> :class:`~nurbs_cnc.core.program.Block`: the steps every reader shares.

An arc's centre is moved into the plane of its start and, when the post rounded it so that the
end lies off the start's circle by at most ``arc_radius_tolerance``, onto the chord's bisector
(both ends on one circle); a larger mismatch is refused. A move that goes nowhere is dropped
with a warning (its stop, if any, carries over to the next move). Inverse-time feeds become
mm/s once the block's length is known.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.program.blocks import Block, BlockProgram

__all__ = ["BlockBuilder"]


class BlockBuilder:
    """Collects the blocks of one program; ``where(line)`` is 'file:line' for messages."""

    def __init__(self, source: str, arc_radius_tolerance: float):
        self.source = source
        self.arc_radius_tolerance = float(arc_radius_tolerance)
        self.blocks: list[Block] = []
        self.warnings: list[str] = []
        self._carried_stop = ""
        self.start_line = 0           # the line that set where the first block starts

    def where(self, line: int) -> str:
        return f"{self.source}:{line}"

    def warn(self, line: int, message: str) -> None:
        self.warnings.append(f"{self.where(line)}: {message}")

    def _arc_centre(self, start, end, centre, normal, line: int, text: str) -> np.ndarray:
        """The centre in the start's plane, moved onto the bisector of a rounded arc's ends."""
        centre = centre + float((start - centre) @ normal) * normal
        r_start = float(np.linalg.norm(start - centre))
        to_end = end - centre
        in_plane = to_end - float(to_end @ normal) * normal
        r_end = float(np.linalg.norm(in_plane))
        if not np.isfinite(r_start) or r_start <= 1e-9:
            raise InputError(f"{self.where(line)}: arc of zero radius: the centre is the start point ({text})")
        mismatch = abs(r_end - r_start)
        if mismatch > self.arc_radius_tolerance:
            raise InputError(f"{self.where(line)}: the arc's radius is {r_start:.6g} mm at its start and {r_end:.6g} mm "
                             f"at its end ({mismatch:.3g} mm apart, more than arc_radius_tolerance = "
                             f"{self.arc_radius_tolerance:g} mm); check its centre words ({text})")
        chord = (centre + in_plane) - start
        length = float(np.linalg.norm(chord))
        if length > 1e-9:
            u = chord / length
            middle = start + 0.5 * chord
            centre = centre - float((centre - middle) @ u) * u
        return centre

    def add(self, motion: str, start, end, axis_start=None, axis_end=None, *, centre=None, normal=None,
            turns: int = 0, feed=None, feed_mode: str = "per_minute", inverse_time=None, tool=None, spindle=None,
            stop_before: str = "", blend: float | None = None, line: int = 0, text: str = "",
            quiet: bool = False) -> Block | None:
        """Append one move (workpiece frame, mm); returns the Block, or None for a move that goes
        nowhere (with a warning unless ``quiet``: a move that only sets where the tool starts).
        ``inverse_time`` is G93's F [1/min]: the block takes 60 / F s."""
        start, end = np.asarray(start, float), np.asarray(end, float)
        if not math.isfinite(float(start.sum() + end.sum())):
            raise InputError(f"{self.where(line)}: the move's position is not a finite number ({text})")
        if motion in ("arc_cw", "arc_ccw"):
            normal = np.asarray(normal, float)
            normal = normal / np.linalg.norm(normal)
            centre = self._arc_centre(start, end, np.asarray(centre, float), normal, line, text)
        duration = None if inverse_time is None else 60.0 / float(inverse_time)
        stop = stop_before or self._carried_stop
        try:
            block = Block(motion, start, end, axis_start, axis_end, centre=centre, normal=normal, turns=turns,
                          feed=feed, feed_mode=feed_mode, duration=duration, tool=tool, spindle=spindle,
                          stop_before=stop, blend=blend, line=line, text=text)
        except InputError as error:
            raise InputError(f"{self.source}:{str(error).removeprefix('line ')}") from None
        if block.is_zero:
            if not self.blocks:
                self.start_line = line
            if not quiet:
                self.warn(line, f"the move goes nowhere (zero length, no tool-axis turn) and is skipped ({text})")
            self._carried_stop = stop
            return None
        if duration is not None and block.length > 0.0:
            block = dataclasses.replace(block, feed=block.length / duration)
        self._carried_stop = ""
        self.blocks.append(block)
        return block

    def program(self, format: str, source_units: str, tolerances=None) -> BlockProgram:
        if not self.blocks:
            raise InputError(f"{self.source}: no moves found")
        return BlockProgram(tuple(self.blocks), source=self.source, format=format, source_units=source_units,
                            warnings=tuple(self.warnings), tolerances=tolerances or {}, start_line=self.start_line)
