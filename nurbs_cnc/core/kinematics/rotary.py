"""Rotary positions A, C from tool orientations: branches, the A = 0 pole, a continuous C.

Eq. 4.32 gives O = [sin A sin C, sin A cos C, cos A], so every orientation off the C axis has two
solutions, (A, C) and (-A, C + pi) (Eq. 4.33 returns the first, A in [0, pi]). On the C axis
(sin A = 0, the tool parallel to C) C is undefined.

Branch rule (``branch``):

* ``'positive'`` / ``'negative'``: A >= 0 / A <= 0 at every sample. A path through the pole then
  needs a half turn of C there (reported, not hidden: ``c`` jumps by pi).
* ``'auto'`` on a path: consecutive samples keep the branch unless the other one is nearer in
  joint space, ``(dA^2 + dC^2)``. Crossing the pole this switches branch, so A changes sign and C
  stays put instead of making a half turn; grazing the pole closer than the sample spacing it
  does the same, which is the motion the C drive can follow. The switches are independent of the
  branch the path starts on (both distances are symmetric in it), so the whole choice reduces
  to one start sign: the one keeping A inside its stroke, and if both do, the one nearest
  ``previous`` (the axis position before the first sample), else the positive one (Eq. 4.33).
  If neither keeps A inside, LimitError (with ``check_strokes=False``: the preferred one). The
  rule assumes path samples closer than the joint motion's features (interpolator or scheduler
  sampling); for sparse, unrelated poses use ``path=False``.
* ``'auto'`` on independent poses (``path=False``): per sample, positive if inside the A stroke,
  else negative.

C is unwrapped along a path (no +-pi jumps; the C axis has no stroke). It starts within pi of
``previous`` if given, else in (-pi, pi]. A is an angle of limited stroke and is not unwrapped.

Pole (``rho = hypot(O_i, O_j) <= singular_tol``): the sample is flagged singular, A is computed as
usual (+-atan2(rho, O_k), so |A| <= singular_tol) and C holds the last defined value (the next
one for samples at the start of a path, ``previous``' C if given). The orientation error at a
flagged sample is at most 2 * singular_tol rad.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import LimitError

TWO_PI = 2.0 * np.pi


def wrap_pi(x: np.ndarray) -> np.ndarray:
    """Angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - x, TWO_PI)


@dataclass(frozen=True)
class RotarySolution:
    """A, C (N,) [rad]; branch (N,) int8, +1 where A >= 0 solves Eq. 4.33 as printed, -1 for
    (-A, C + pi); singular (N,) bool; flips: sample indices where the branch changes."""

    a: np.ndarray
    c: np.ndarray
    branch: np.ndarray
    singular: np.ndarray
    flips: np.ndarray


def _held(c: np.ndarray, defined: np.ndarray, fallback: float) -> np.ndarray:
    """C with undefined samples holding the last defined value (the next one at the start)."""
    if not defined.any():
        return np.full_like(c, fallback)
    index = np.arange(c.size)
    last = np.maximum.accumulate(np.where(defined, index, -1))
    nxt = np.minimum.accumulate(np.where(defined, index, c.size)[::-1])[::-1]
    return c[np.where(last >= 0, last, nxt)]


def _path_flips(a_pos: np.ndarray, c_pos: np.ndarray) -> np.ndarray:
    """True at k where sample k should be on the other branch than sample k-1 (nearest in (A, C))."""
    flip = np.zeros(a_pos.size, dtype=bool)
    dc = wrap_pi(np.diff(c_pos))
    same = np.diff(a_pos) ** 2 + dc ** 2
    other = (a_pos[1:] + a_pos[:-1]) ** 2 + wrap_pi(dc + np.pi) ** 2
    flip[1:] = other < same
    return flip


def _inside(a: np.ndarray, stroke) -> np.ndarray:
    if stroke is None:
        return np.ones(a.shape, dtype=bool)
    return (a >= stroke[0]) & (a <= stroke[1])


def _no_branch_fits(a_pos, candidates, stroke) -> LimitError:
    parts = []
    for sign in candidates:
        a = sign * a_pos
        k = int(np.argmax(~_inside(a, stroke)))
        label = "positive" if sign[0] > 0 else "negative"
        parts.append(f"starting on the {label} branch A = {a[k]:.6g} rad at sample {k}")
    return LimitError(f"axis 'a' leaves its stroke [{stroke[0]:g}, {stroke[1]:g}] rad on both A/C branches: "
                      + "; ".join(parts))


def solve_rotary(O: np.ndarray, *, branch: str = "auto", path: bool = True, previous_ac=None,
                 a_stroke=None, enforce_stroke: bool = True, singular_tol: float = 1e-9) -> RotarySolution:
    """Rotary positions for unit orientations O (N, 3) in the workpiece frame (Eq. 4.33).

    ``previous_ac``: (A, C) before the first sample or None; ``a_stroke``: (low, high) [rad] or None.
    Raises LimitError if ``branch='auto'`` finds no branch inside the A stroke and ``enforce_stroke``;
    otherwise that case falls back to the preferred branch (positive, or nearest ``previous_ac``).
    """
    n = O.shape[0]
    rho = np.hypot(O[:, 0], O[:, 1])
    singular = rho <= singular_tol
    # atan2(rho, O_k) equals arccos(O_k) (Eq. 4.33) for unit O but keeps full precision near the pole.
    a_pos = np.arctan2(rho, O[:, 2])
    c_pos = np.arctan2(O[:, 0], O[:, 1])  # Eq. 4.33: atan2(O_i, O_j)
    fallback = 0.0 if previous_ac is None else float(previous_ac[1])
    if path:
        c_pos = _held(c_pos, ~singular, fallback)
    else:
        c_pos = np.where(singular, fallback, c_pos)

    ones = np.ones(n)
    if branch == "positive":
        sign = ones
    elif branch == "negative":
        sign = -ones
    elif not path:
        pos_ok = _inside(a_pos, a_stroke)
        neg_ok = _inside(-a_pos, a_stroke)
        if enforce_stroke and not (pos_ok | neg_ok).all():
            k = int(np.argmax(~(pos_ok | neg_ok)))
            raise LimitError(f"axis 'a' leaves its stroke [{a_stroke[0]:g}, {a_stroke[1]:g}] rad at sample {k} "
                             f"on both A/C branches (A = +-{a_pos[k]:.6g} rad)")
        sign = np.where(pos_ok | ~neg_ok, 1.0, -1.0)
    else:
        relative = np.where(np.cumsum(_path_flips(a_pos, c_pos)) % 2 == 1, -1.0, 1.0)
        candidates = [relative, -relative]
        if previous_ac is not None:
            def distance(s):
                return (s[0] * a_pos[0] - previous_ac[0]) ** 2 + \
                    wrap_pi(c_pos[0] + (np.pi if s[0] < 0 else 0.0) - previous_ac[1]) ** 2
            candidates.sort(key=distance)
        fitting = [s for s in candidates if _inside(s * a_pos, a_stroke).all()]
        if not fitting and enforce_stroke:
            raise _no_branch_fits(a_pos, candidates, a_stroke)
        sign = (fitting or candidates)[0]

    a = sign * a_pos
    c = c_pos + np.where(sign < 0, np.pi, 0.0)
    if not path:
        c = np.where(singular, fallback, wrap_pi(c))
    elif singular.all():
        c = np.full(n, fallback)
    else:
        c = np.unwrap(c)
        if previous_ac is not None:
            c += TWO_PI * np.round((previous_ac[1] - c[0]) / TWO_PI)
            c[:int(np.argmax(~singular))] = previous_ac[1]  # leading pole samples hold the previous C
        else:
            c += wrap_pi(c[0]) - c[0]
    branch_arr = np.where(sign < 0, -1, 1).astype(np.int8)
    flips = np.flatnonzero(np.diff(branch_arr)) + 1
    return RotarySolution(a=a, c=c, branch=branch_arr, singular=singular, flips=flips)
