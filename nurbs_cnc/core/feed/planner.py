"""Multi-segment feed planning under a constraint curve (thesis Sec. 4.5, Fig. 4.8-4.9).

The profile is a sequence of constant-feed plateaus joined by limited-jerk (or jerk-continuous)
transitions, starting from rest at s = 0 and stopping at s = S:

1. Plateaus. The path is cut into runs of grid cells over which the constraint curve varies by
   less than ``level_ratio``; each run becomes a plateau whose feed is the curve's minimum over it
   (the thesis' 'minimum peaks of the constraint curve'; a finer ratio follows slopes with more
   steps). Cell minima are used, so a plateau is under the curve's linear interpolant everywhere.
2. Hosting. A transition between two plateaus runs inside the higher one: an acceleration at its
   start, a deceleration at its end (ending exactly where the lower plateau begins). Feed is
   monotone in a transition, so it never exceeds the plateau's feed and the profile stays under
   the curve by construction. Transition lengths are L_min of Eq. 4.84-4.87 / 4.90.
3. Backtracking. A plateau too short for what it hosts has its feed lowered to the highest feed
   whose transitions fit: for one transition the reachable feed of Eq. 4.92; for two (a peak) by
   bisection. Lowering a plateau lengthens the deceleration into it that the previous plateau
   hosts, which may have to be lowered in turn - the backtracking of Eq. 4.88-4.89. A plateau that
   has to drop to its neighbour's feed merges with it. Plateaus are settled lowest first, so a
   settled low plateau is never revisited by a higher one's change.
4. Local tangential limits. A transition uses A = min A_local and J = min J_local over its own
   span (see :mod:`constraints`); its length is found by a short fixed point, because a longer
   span can only lower the minima.

With ``level_ratio=None`` the planner tries a few ratios and keeps the fastest profile.
"""
from __future__ import annotations

import bisect
import heapq
import math
import time
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from nurbs_cnc.core.errors import ConvergenceError, InputError
from nurbs_cnc.core.feed.constraints import ConstraintCurve
from nurbs_cnc.core.feed.limited_jerk import RAMP_FACTOR, SHAPES, Transition, _scalar_length, _scalar_reachable
from nurbs_cnc.core.feed.profile import FeedProfile, Segment, profile_from_pieces

LEVEL_RATIOS = (1.05, 1.1, 1.2, 1.4, 2.0)
MAX_SAMPLES = 1e9          # a schedule longer than this many interpolation periods is refused


class ScheduleStatus(str, Enum):
    """Outcome of :meth:`FeedScheduler.plan`.

    ``OK``: every transition uses the full A_max and J_max. ``REDUCED_LIMITS``: some transitions
    use a lower tangential acceleration or jerk so that the drives stay within their limits.
    """

    OK = "ok"
    REDUCED_LIMITS = "reduced_limits"


@dataclass(frozen=True)
class Plateau:
    """A constant-feed stretch [s0, s1] at ``feed`` (including the transitions it hosts)."""

    s0: float
    s1: float
    feed: float


@dataclass(frozen=True)
class ScheduleResult:
    """What :meth:`FeedScheduler.plan` returns (ruckig style: one result object with a status)."""

    status: ScheduleStatus
    profile: FeedProfile
    curve: ConstraintCurve
    plateaus: tuple[Plateau, ...]
    level_ratio: float
    backtracks: int
    merges: int
    compute_time: float
    message: str = ""
    candidates: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return self.profile.duration

    def summary(self) -> dict:
        """JSON-able digest for reports and the feed-profile document."""
        segments = self.profile.segments
        return {
            "status": self.status.value,
            "message": self.message,
            "duration": self.profile.duration,
            "length": self.profile.length,
            "shape": self.profile.shape,
            "plateaus": len(self.plateaus),
            "transitions": sum(seg.kind != "cruise" for seg in segments),
            "level_ratio": self.level_ratio,
            "backtracks": self.backtracks,
            "merges": self.merges,
            "max_feed": max(p.feed for p in self.plateaus),
            "compute_time_s": self.compute_time,
            "candidates": {str(k): v for k, v in self.candidates.items()},
            "constraints": self.curve.summary(),
        }


class _RangeMin:
    """O(1) minimum of values[i0..i1] (sparse table)."""

    def __init__(self, values: np.ndarray):
        self.table = [np.asarray(values, dtype=float)]
        width = 1
        while 2 * width <= self.table[0].size:
            prev = self.table[-1]
            self.table.append(np.minimum(prev[:-width], prev[width:]))
            width *= 2

    def __call__(self, i0: int, i1: int) -> float:
        k = (i1 - i0 + 1).bit_length() - 1
        row = self.table[k]
        return float(min(row[i0], row[i1 - (1 << k) + 1]))


class _Node:
    __slots__ = ("lo", "hi", "level", "prev", "next", "alive", "key")

    def __init__(self, lo: int, hi: int, level: float):
        self.lo, self.hi, self.level = lo, hi, level
        self.prev = self.next = None
        self.alive = True


class _Plan:
    """Leveling of one plateau partition; see the module docstring."""

    def __init__(self, curve: ConstraintCurve, shape: str):
        self.s = curve.s
        self.s_list = curve.s.tolist()
        self.S = curve.length
        self.shape = shape
        self.factor = RAMP_FACTOR[shape]
        self.A_min = _RangeMin(curve.A_local)
        self.J_min = _RangeMin(curve.J_local)
        self.n = curve.s.size
        self.backtracks = 0
        self.merges = 0

    # -- transitions with span-local limits -----------------------------------------------------
    def _limits(self, a: float, b: float) -> tuple[float, float]:
        """Smallest A_local, J_local over the grid cells that [a, b] touches."""
        i0 = max(bisect.bisect_right(self.s_list, a) - 1, 0)
        i1 = min(bisect.bisect_left(self.s_list, b), self.n - 1)
        i1 = max(i1, i0)
        return self.A_min(i0, i1), self.J_min(i0, i1)

    def transition(self, anchor: float, f_lo: float, f_hi: float, forward: bool) -> tuple[float, float, float]:
        """(L, A, J) of the transition f_lo <-> f_hi starting (forward) or ending at ``anchor``."""
        if f_hi <= f_lo:
            return 0.0, 0.0, 0.0
        A, J = self._limits(anchor, anchor)
        for _ in range(64):
            L = _scalar_length(f_lo, f_hi, A, J / self.factor)
            A2, J2 = self._limits(anchor, anchor + L) if forward else self._limits(anchor - L, anchor)
            if A2 >= A and J2 >= J:
                return L, A, J
            A, J = min(A, A2), min(J, J2)
        A, J = self.A_min(0, self.n - 1), self.J_min(0, self.n - 1)
        return _scalar_length(f_lo, f_hi, A, J / self.factor), A, J

    def need(self, node: _Node, level: float) -> float:
        """Length the transitions hosted by ``node`` take at feed ``level``."""
        left = node.prev.level if node.prev else 0.0
        right = node.next.level if node.next else 0.0
        total = 0.0
        if left < level:
            total += self.transition(self.s_list[node.lo], left, level, True)[0]
        if right < level:
            total += self.transition(self.s_list[node.hi], right, level, False)[0]
        return total

    # -- leveling -------------------------------------------------------------------------------
    def level(self, cells: list[tuple[int, int, float]]) -> list[_Node]:
        nodes = [_Node(lo, hi, c) for lo, hi, c in cells]
        for a, b in zip(nodes, nodes[1:]):
            a.next, b.prev = b, a
        heap = [(node.level, i, node) for i, node in enumerate(nodes)]
        heapq.heapify(heap)
        counter = len(nodes)
        budget = 200 * len(nodes) + 1000
        while heap:
            budget -= 1
            if budget < 0:
                raise ConvergenceError("feed planning did not settle the plateau feeds; "
                                       "try another level_ratio")
            _, _, node = heapq.heappop(heap)
            if not node.alive:
                continue
            changed = self._settle(node)
            for other in changed:
                counter += 1
                heapq.heappush(heap, (other.level, counter, other))
        out = []
        node = nodes[0]
        while node.prev is not None:
            node = node.prev
        while node is not None:
            out.append(node)
            node = node.next
        return out

    def _settle(self, node: _Node) -> list[_Node]:
        """Make ``node`` host its transitions; returns the plateaus to re-check."""
        length = self.s_list[node.hi] - self.s_list[node.lo]
        if self.need(node, node.level) <= length:
            return []
        left = node.prev.level if node.prev else 0.0
        right = node.next.level if node.next else 0.0
        lower = [x for x in (left, right) if x < node.level]
        floor = max(lower)
        if len(lower) == 1:
            # One hosted transition filling the whole plateau: Eq. 4.92 with the plateau's limits.
            A, J = self.A_min(node.lo, node.hi), self.J_min(node.lo, node.hi)
            new = min(_scalar_reachable(floor, length, A, J / self.factor) * (1.0 - 1e-12), node.level)
            if new > floor and self.need(node, new) > length:
                new = self._bisect(node, floor, new, length)
        else:
            new = floor
            if self.need(node, floor) <= length:
                new = self._bisect(node, floor, node.level, length)
        self.backtracks += 1
        if new <= floor * (1.0 + 1e-12):
            return self._merge(node, floor)
        node.level = new
        return [x for x in (node.prev, node.next) if x is not None and x.level > new]

    def _bisect(self, node: _Node, lo: float, hi: float, length: float) -> float:
        """Highest feed in [lo, hi) whose hosted transitions fit ``length`` (lo fits)."""
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.need(node, mid) <= length:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-12 * hi:
                break
        return lo

    def _merge(self, node: _Node, floor: float) -> list[_Node]:
        """Fold ``node`` into the neighbour at feed ``floor`` (the higher of its lower neighbours)."""
        if node.prev is not None and node.prev.level == floor:
            keep = node.prev
            keep.hi = node.hi
            keep.next = node.next
            if node.next is not None:
                node.next.prev = keep
        else:
            keep = node.next
            keep.lo = node.lo
            keep.prev = node.prev
            if node.prev is not None:
                node.prev.next = keep
        node.alive = False
        self.merges += 1
        return [keep] + [x for x in (keep.prev, keep.next) if x is not None and x.level > keep.level]

    # -- realization ----------------------------------------------------------------------------
    def realize(self, nodes: list[_Node]) -> tuple[list, list[Segment], float, float]:
        """Pieces of s(t), the segment table, and the smallest A, J any transition uses."""
        pieces: list[tuple[float, np.ndarray, str, float, float]] = []
        A_used, J_used = math.inf, math.inf
        for node in nodes:
            left = node.prev.level if node.prev else 0.0
            right = node.next.level if node.next else 0.0
            c = node.level
            s0, s1 = self.s_list[node.lo], self.s_list[node.hi]
            position = s0
            if left < c:
                L, A, J = self.transition(s0, left, c, True)
                A_used, J_used = min(A_used, A), min(J_used, J)
                for duration, coef in Transition(left, c, A, J, self.shape, s0).pieces():
                    pieces.append((duration, coef, "accel", A, J))
                position = s0 + L
            decel = None
            if right < c:
                L, A, J = self.transition(s1, right, c, False)
                A_used, J_used = min(A_used, A), min(J_used, J)
                decel = (s1 - L, A, J)
                end_cruise = s1 - L
            else:
                end_cruise = s1
            if end_cruise > position:
                coef = np.zeros(6)
                coef[0], coef[1] = position, c
                pieces.append(((end_cruise - position) / c, coef, "cruise", 0.0, 0.0))
            if decel is not None:
                start, A, J = decel
                for duration, coef in Transition(c, right, A, J, self.shape, max(start, position)).pieces():
                    pieces.append((duration, coef, "decel", A, J))
        return self._chain(pieces), A_used, J_used

    def _chain(self, pieces):
        """Start every piece where the previous one ends (so s is continuous and monotone to
        rounding) and group consecutive phases into segments."""
        out, segments = [], []
        t = 0.0
        previous_end = 0.0
        current = None
        for duration, coef, kind, A, J in pieces:
            coef = coef.copy()
            coef[0] = previous_end
            powers = duration ** np.arange(6)
            end_s = float(coef @ powers)
            end_f = float((np.arange(1, 6) * coef[1:]) @ powers[:5])
            out.append((duration, coef))
            t_end = t + duration
            if current is not None and current["kind"] == kind and kind != "cruise" and current["A"] == A \
                    and current["J"] == J and current["open"]:
                current.update(t1=t_end, s1=end_s, f1=end_f)
            else:
                if current is not None:
                    segments.append(current)
                current = dict(kind=kind, t0=t, t1=t_end, s0=previous_end, s1=end_s, f0=float(coef[1]),
                               f1=end_f, A=A, J=J, open=True)
            # A transition is closed once its acceleration is back to zero.
            if kind != "cruise":
                end_a = float((np.arange(2, 6) * np.arange(1, 5) * coef[2:]) @ powers[:4])
                current["open"] = abs(end_a) > 1e-9 * max(A, 1.0)
            t = t_end
            previous_end = end_s
        if current is not None:
            segments.append(current)
        table = [Segment(**{k: v for k, v in seg.items() if k != "open"}) for seg in segments]
        return out, table


def _partition(cells: np.ndarray, ratio: float) -> list[tuple[int, int, float]]:
    """Greedy runs of cells whose max / min stays below ``ratio``: (lo, hi, min) point indices."""
    runs = []
    start = 0
    lo = hi = float(cells[0])
    values = cells.tolist()
    for i in range(1, len(values)):
        v = values[i]
        new_lo, new_hi = min(lo, v), max(hi, v)
        if new_hi > ratio * new_lo:
            runs.append((start, i, lo))
            start, lo, hi = i, v, v
        else:
            lo, hi = new_lo, new_hi
    runs.append((start, len(values), lo))
    return runs


@dataclass(frozen=True)
class FeedScheduler:
    """Plans the feed profile of a constraint curve: ``FeedScheduler(...).plan(curve)``.

    profile : 'limited-jerk' (thesis) or 'smooth' (jerk-continuous cubic-acceleration ramps).
    level_ratio : plateau partition ratio (> 1), a sequence of them, or None for the default set
        (the fastest resulting profile is kept).
    """

    profile: str = "limited-jerk"
    level_ratio: float | tuple[float, ...] | None = None

    def __post_init__(self):
        if self.profile not in SHAPES:
            raise InputError(f"profile must be one of {SHAPES}, got {self.profile!r}")
        ratios = self.ratios
        for r in ratios:
            if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 1.0:
                raise InputError(f"level_ratio must be finite and > 1, got {r!r}")

    @property
    def ratios(self) -> tuple[float, ...]:
        if self.level_ratio is None:
            return LEVEL_RATIOS
        if isinstance(self.level_ratio, (list, tuple)):
            if not self.level_ratio:
                raise InputError("level_ratio must not be an empty sequence")
            return tuple(self.level_ratio)
        return (self.level_ratio,)

    def plan(self, curve: ConstraintCurve) -> ScheduleResult:
        if not isinstance(curve, ConstraintCurve):
            raise InputError(f"plan() takes a ConstraintCurve, got {type(curve).__name__}")
        started = time.perf_counter()
        S = curve.length
        if S / float(curve.feed.max()) / curve.Ts > MAX_SAMPLES:
            raise InputError(f"the feed limits ({curve.feed.max():.3g} mm/s at best) are too small to move: "
                             f"{S:g} mm would take more than {MAX_SAMPLES:.0e} samples of {curve.Ts:g} s")
        cells = np.minimum(curve.feed[:-1], curve.feed[1:])
        best = None
        candidates = {}
        for ratio in self.ratios:
            plan = _Plan(curve, self.profile)
            nodes = plan.level(_partition(cells, ratio))
            (pieces, segments), A_used, J_used = plan.realize(nodes)
            duration = sum(d for d, _ in pieces)
            candidates[ratio] = duration
            if best is None or duration < best[0]:
                best = (duration, ratio, plan, nodes, pieces, segments, A_used, J_used)
        duration, ratio, plan, nodes, pieces, segments, A_used, J_used = best
        if duration / curve.Ts > MAX_SAMPLES:
            raise InputError(f"V_max / the feed limits are too small to move: the schedule takes {duration:.3g} s, "
                             f"more than {MAX_SAMPLES:.0e} samples of {curve.Ts:g} s")
        profile = profile_from_pieces(pieces, S, self.profile, segments)
        plateaus = tuple(Plateau(float(curve.s[n.lo]), float(curve.s[n.hi]), n.level) for n in nodes)
        reduced = A_used < curve.A_max or J_used < curve.J_max
        status = ScheduleStatus.REDUCED_LIMITS if reduced else ScheduleStatus.OK
        message = (f"{len(plateaus)} plateaus, {duration:.4f} s over {S:.4f} mm"
                   + (f"; transitions reduced to A >= {A_used:.4g}, J >= {J_used:.4g} where the drives need it"
                      if reduced else ""))
        return ScheduleResult(status=status, profile=profile, curve=curve, plateaus=plateaus, level_ratio=ratio,
                              backtracks=plan.backtracks, merges=plan.merges,
                              compute_time=time.perf_counter() - started, message=message,
                              candidates=candidates)
