"""Real-time interpolation of the toolpath (thesis Sec. 4.2): displacement s(k) -> curve parameter u(k).

Natural (Eq. 4.3), first- and second-order Taylor (Eq. 4.6, 4.8), Taylor with the knot-span check of
Lei et al. (Sec. 4.2.1) and the multi-segment feed correction polynomial (Eq. 4.9-4.21), behind one
:class:`Interpolator`; a whole part program over all its segments (:class:`ProgramInterpolator`); the feed-fluctuation statistics of Eq. 4.93-4.94.
"""
from __future__ import annotations

from nurbs_cnc.core.geometry.arclength_inverse import arc_length_inverse
from nurbs_cnc.core.interpolation.fcp import FcpStepper, FeedCorrectionPolynomial
from nurbs_cnc.core.interpolation.fcp_fit import fit_feed_correction
from nurbs_cnc.core.interpolation.fluctuation import FeedFluctuation, feed_fluctuation
from nurbs_cnc.core.interpolation.interpolator import (
    METHODS,
    InterpolationResult,
    InterpolationStatus,
    Interpolator,
    displacement_from_feed,
)
from nurbs_cnc.core.interpolation.natural import NaturalInterpolation
from nurbs_cnc.core.interpolation.program import STOP_SNAP, ProgramInterpolationResult, ProgramInterpolator
from nurbs_cnc.core.interpolation.taylor import TaylorStepper
from nurbs_cnc.core.interpolation.taylor_knots import KnotSpanTaylorStepper

__all__ = [
    "METHODS",
    "FcpStepper",
    "FeedCorrectionPolynomial",
    "FeedFluctuation",
    "InterpolationResult",
    "InterpolationStatus",
    "Interpolator",
    "KnotSpanTaylorStepper",
    "NaturalInterpolation",
    "ProgramInterpolationResult",
    "ProgramInterpolator",
    "STOP_SNAP",
    "TaylorStepper",
    "arc_length_inverse",
    "displacement_from_feed",
    "feed_fluctuation",
    "fit_feed_correction",
]
