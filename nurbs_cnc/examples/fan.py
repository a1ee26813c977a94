"""A fan-shaped X-Y toolpath with four sharp turns (stand-in for the thesis' unpublished 89-point fan).

The thesis' fan (Sec. 3.4.4, 4.7: 89 points, 125 x 125 mm, a quintic of 55 control points, 602.075
mm, four sharper curves in Fig. 4.13, feed 20 mm/s there in Fig. 4.17) is not listed, so this module
builds one of the same kind: the outline of a 50 deg sector of radius R = 149.6 mm whose pivot
corner is rounded (radius 18 mm), with a double rib along its axis:

    lower rib (outwards, 5 mm below the axis) | turn 1 | outer arc | turn 2 | lower edge (inwards) |
    rounded pivot corner, crossing the axis; then the mirror image: upper edge, turn 3, outer arc,
    turn 4, upper rib back (the path ends 10 mm above where it starts).

Each half is defined by its curvature along its arc length s (an intrinsic equation), so that the
turns are smooth and of a chosen size: kappa(s) is a Gaussian bump of area dphi per turn (-(90 deg +
the rib's angle at the arc) and -90 deg) plus Gaussian-smoothed steps of -1/R on the outer arc and
-1/18 mm on the pivot corner; heading and position are its integrals. Every turn peaks at
``TURN_CURVATURE`` = 0.3 1/mm (a rounding radius of ~3 mm): with the feed study's V_max 200, A 4905,
J 5e4 and Table 4.2's drives, Eq. 4.77 caps the feed at 19.5 mm/s on a circle of that curvature
(mostly through its 3 |Q_ss| f A_max term: A_max turned by the curvature), the thesis' 20 mm/s; the
curvature rule (k* = 2) would allow 174 mm/s, the chord rule (1 um at 1 ms) 163 mm/s. Sharper turns
would be slower than the thesis (1 1/mm: 5.9 mm/s), gentler ones faster. The pivot corner (0.056
1/mm) is gentle: it holds the thesis' curve to 100 mm/s between turns 2 and 3 (the ladder: 173).

Points: 45 per half (the middle one, on the axis, shared), 89 in all, z = 0, placed where a density
is integrated evenly: the larger of sqrt(|kappa| / 8 e) (chords of equal sagitta e) and 1 / 12 mm,
normalized to 44 intervals. Spacing: 1.2 mm at the turns to 10.9 mm on the edges. The data span
125.8 x 124.5 mm centred on the X-Y table's (150, 150) mm, > 87 mm from every stroke end; the
polyline is 601.79 mm. The first half shifted to the origin and scaled to 370 mm wide is the
45-point, 370 x 183 mm path of the thesis' fit study (``fan_half``).

The default options fit it as any CL file (``fan_fit``); the thesis-like quintic of 55 control
points the interpolation, feed and X-Y loop studies use is the committed ``fan_toolpath`` (see
fan_toolpath.py for its settings and why the thesis' printed alpha cannot hold these turns).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

NAME = "fan"
DESCRIPTION = ("Fan-shaped X-Y CL data: 89 points, ~126 x 125 mm at the table centre, four sharp turns "
               "(~0.3 1/mm), ~602 mm (CSV, z = 0)")

R = 149.6                          # sector radius, mm
HALF_ANGLE = np.radians(25.0)      # sector half angle
RIB_OFFSET = 5.0                   # ribs at +-5 mm from the axis, mm
RIB_START = 38.7                   # inner end of the ribs from the pivot, mm (sets the length, ~602 mm)
CORNER_RADIUS = 18.0               # rounded pivot corner, mm
TURN_CURVATURE = 0.3               # peak curvature of each turn, 1/mm
STEP_WIDTH = 2.0                   # Gaussian width smoothing the arc and corner curvature steps, mm
SAGITTA, SPACING_MAX = 0.07, 12.0   # point density, mm
POINTS_PER_HALF = 45
CENTRE = np.array([150.0, 150.0])  # the middle of the X-Y table's 300 mm strokes
HALF_WIDTH = 370.0                 # mm, the fit study's size (Sec. 3.4.4)
_DS = 0.005                        # integration step along s, mm


def _gauss(x, width):
    return np.exp(-0.5 * (x / width) ** 2) / (width * np.sqrt(2.0 * np.pi))


def _curve(theta_e: float):
    """The first half for a rib meeting the outer arc at polar angle -theta_e: s (n,), kappa (n,),
    points (n, 2) relative to the pivot (the fan's axis is y = 0), the two turns' s (2,)."""
    from scipy.integrate import cumulative_simpson
    from scipy.special import ndtr

    # Piece lengths of the unrounded outline: rib, outer arc, edge, half the pivot corner.
    s1 = R * np.cos(theta_e) - RIB_START
    s2 = s1 + R * (HALF_ANGLE - theta_e)
    s3 = s2 + R - CORNER_RADIUS / np.tan(HALF_ANGLE)
    S = s3 + CORNER_RADIUS * (0.5 * np.pi - HALF_ANGLE)
    s = np.linspace(0.0, S, int(np.ceil(S / _DS)) + 1)
    turns = [(s1, -(0.5 * np.pi + theta_e)), (s2, -0.5 * np.pi)]        # right turns (clockwise)
    kappa = sum(dphi * _gauss(s - at, abs(dphi) / (TURN_CURVATURE * np.sqrt(2.0 * np.pi))) for at, dphi in turns)

    def step(a, b):
        return ndtr((s - a) / STEP_WIDTH) - ndtr((s - b) / STEP_WIDTH)

    # The corner's step runs on past the end: the mirrored half continues it (kappa is even there).
    kappa = kappa - step(s1, s2) / R - step(s3, 2.0 * S - s3) / CORNER_RADIUS
    phi = cumulative_simpson(kappa, x=s, initial=0.0)                   # heading, 0 along the rib
    xy = np.column_stack([cumulative_simpson(np.cos(phi), x=s, initial=0.0),
                          cumulative_simpson(np.sin(phi), x=s, initial=0.0)]) + [RIB_START, -RIB_OFFSET]
    return s, kappa, xy, np.array([s1, s2])


@lru_cache(maxsize=1)
def _layout() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points 0..44 relative to the pivot (45, 2) mm, point 44 on the axis; their arc length (45,)
    and that of the two turns (2,) along the half."""
    from scipy.integrate import cumulative_simpson
    from scipy.optimize import brentq

    # The rib's angle at the outer arc that puts the end of the half on the axis (heading +90 deg).
    theta_e = brentq(lambda t: _curve(t)[2][-1, 1], 1e-3, 0.3, xtol=1e-14)
    s, kappa, xy, turns = _curve(theta_e)
    density = np.maximum(1.0 / SPACING_MAX, np.sqrt(np.abs(kappa) / (8.0 * SAGITTA)))
    cumulative = cumulative_simpson(density, x=s, initial=0.0)
    sk = np.interp(np.linspace(0.0, cumulative[-1], POINTS_PER_HALF), cumulative, s)
    half = np.column_stack([np.interp(sk, s, xy[:, 0]), np.interp(sk, s, xy[:, 1])])
    half[-1, 1] = 0.0                                                   # on the axis to rounding
    for a in (half, sk, turns):
        a.setflags(write=False)                                         # shared by the cache
    return half, sk, turns


def positions() -> np.ndarray:
    """The 89 CC points, (89, 3) mm."""
    half = _layout()[0]
    full = np.vstack([half, (half[:-1] * [1.0, -1.0])[::-1]])
    full = full + (CENTRE - 0.5 * (full.min(axis=0) + full.max(axis=0)))
    return np.column_stack([full, np.zeros(full.shape[0])])


def half_positions() -> np.ndarray:
    """The fit study's 45 points: the first half moved to the origin and scaled to 370 mm wide, (45, 3) mm."""
    q = positions()[:POINTS_PER_HALF]
    q = q - q.min(axis=0)
    return q * (HALF_WIDTH / np.ptp(q[:, 0]))


def turn_indices() -> np.ndarray:
    """The data points nearest the four turns' curvature peaks, (4,) indices into ``positions()``."""
    _, sk, turns = _layout()
    first = np.abs(sk[:, None] - turns[None, :]).argmin(axis=0)
    return np.concatenate([first, 2 * (POINTS_PER_HALF - 1) - first[::-1]])


def cl_data():
    from nurbs_cnc.io.cl_files import CLData

    return CLData(positions=positions(), source_id=NAME)


def end_condition():
    """C'(u_m) = S_c t at the last point: the rib's direction t at the chord-length speed S_c."""
    from nurbs_cnc.core.fitting import DerivativeConstraint

    q = positions()
    chords = np.diff(q, axis=0)
    t = chords[-1] / np.linalg.norm(chords[-1])
    return DerivativeConstraint(index=-1, order=1, value=tuple(np.linalg.norm(chords, axis=1).sum() * t))


def build() -> str:
    from nurbs_cnc.io.cl_files import format_csv

    return format_csv(cl_data(), header=DESCRIPTION + "\nx y z: tool tip [mm]")
