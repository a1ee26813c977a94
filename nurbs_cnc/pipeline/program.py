"""A run's inputs, made ready once: the toolpath with its arc-length table and feed correction
polynomial (Sec. 3.5, 4.2.2), the machine, and the scheduled feed profile (Sec. 4.4-4.5).

The graph does the same steps in its nodes (fitter: FCP attached to the document; feed_scheduler:
:func:`schedule_feed`), so both start from identical documents.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import AxisLimits, FeedLimits, FeedProfile, FeedScheduler, drive_constraint_curve
from nurbs_cnc.core.interpolation.fcp import FeedCorrectionPolynomial
from nurbs_cnc.core.kinematics import kinematics_for, to_arc_length
from nurbs_cnc.core.machine import Machine, load_machine
from nurbs_cnc.io.toolpath_document import ToolpathDocument
from nurbs_cnc.pipeline.config import RunConfig

__all__ = ["RunProgram", "attach_feed_correction", "prepare_program", "schedule_feed", "feed_correction_of"]

# Constraint-curve grid spacing [mm]; the planner's profile is checked densely by the feed core.
GRID_SPACING = 0.1
MIN_GRID = 500


@dataclass(frozen=True)
class RunProgram:
    """What the interpolator needs: toolpath (with ``feed_correction``), its FCP, the profile."""

    toolpath: ToolpathDocument
    fcp: FeedCorrectionPolynomial
    profile: FeedProfile
    machine: Machine
    schedule: dict          # ScheduleResult.summary() (or {} for a given profile)


def feed_correction_of(toolpath: ToolpathDocument) -> FeedCorrectionPolynomial:
    if toolpath.feed_correction is None:
        raise InputError(f"toolpath {toolpath.source.get('id')!r} has no feed_correction section; "
                         "attach one with attach_feed_correction (the fitter node does)")
    return FeedCorrectionPolynomial.from_dict(toolpath.feed_correction)


def attach_feed_correction(toolpath: ToolpathDocument, eps_mse: float = 1e-12,
                           arc_length_eps: float | None = None) -> ToolpathDocument:
    """The document with its arc-length table and FCP section (kept when already present)."""
    from nurbs_cnc.core.interpolation.fcp_fit import fit_feed_correction

    doc = toolpath
    if doc.arc_length is None:
        doc = doc.with_arc_length(arc_length_eps if arc_length_eps is not None else min(eps_mse, 1e-8))
    if doc.feed_correction is None:
        fcp = fit_feed_correction(doc.spline().tool_tip, doc.arc_length, eps_mse)
        doc = dataclasses.replace(doc, feed_correction=fcp.to_dict())
    return doc


def _tip_derivatives(toolpath: ToolpathDocument, u: np.ndarray) -> np.ndarray:
    D = toolpath.spline().tool_tip.derivatives(u, 3)              # (4, N, d)
    if D.shape[2] == 2:
        D = np.concatenate([D, np.zeros(D.shape[:2] + (1,))], axis=2)
    return D


def schedule_feed(toolpath: ToolpathDocument, machine: Machine | str, config: RunConfig,
                  fcp: FeedCorrectionPolynomial | None = None):
    """Constraint curve of ``toolpath`` on ``machine`` and the planned profile (ScheduleResult).

    Axis derivatives in arc length come from the analytic IK derivatives (Eq. 4.44-4.54) at
    u(s) = FCP(s) on a uniform s-grid; curvature from the tool tip (Eq. 3.68).
    """
    machine = machine if isinstance(machine, Machine) else load_machine(machine)
    fcp = fcp or feed_correction_of(toolpath)
    S = fcp.length
    n = max(MIN_GRID, int(math.ceil(S / GRID_SPACING)) + 1)
    s = np.linspace(0.0, S, n)
    u = fcp(s)
    C_derivs = _tip_derivatives(toolpath, u)
    spline = toolpath.spline()
    O_derivs = spline.orientation(u, 3) if spline.has_orientation else None
    kin = kinematics_for(machine)
    ik = kin.inverse_derivatives(C_derivs, O_derivs, branch=config.branch, check_strokes=config.check_strokes)
    Q = to_arc_length(ik.derivatives, C_derivs)
    kappa = spline.tool_tip.curvature(u)
    limits = FeedLimits(V_max=config.v_max, A_max=config.a_max, J_max=config.j_max,
                        chord_error=config.chord_error, Ts=machine.sample_time, k_star=config.k_star)
    curve = drive_constraint_curve(s, Q[1], Q[2], Q[3], kappa, AxisLimits.from_machine(machine), limits)
    return FeedScheduler(profile=config.profile).plan(curve)


def prepare_program(toolpath: ToolpathDocument, config: RunConfig, profile: FeedProfile | None = None) -> RunProgram:
    """Attach the FCP (if missing) and schedule the feed (unless ``profile`` is given)."""
    if not isinstance(toolpath, ToolpathDocument):
        raise InputError(f"prepare_program needs a ToolpathDocument, got {type(toolpath).__name__}")
    machine = load_machine(config.machine)
    doc = attach_feed_correction(toolpath, config.eps_mse)
    fcp = feed_correction_of(doc)
    if profile is None:
        result = schedule_feed(doc, machine, config, fcp)
        profile, summary = result.profile, result.summary()
    else:
        summary = {}
    check_lengths(profile, fcp)
    return RunProgram(doc, fcp, profile, machine, summary)


def check_lengths(profile: FeedProfile, fcp: FeedCorrectionPolynomial, rtol: float = 1e-9) -> None:
    if abs(profile.length - fcp.length) > rtol * max(1.0, fcp.length):
        raise InputError(f"feed profile length {profile.length!r} mm differs from the toolpath's feed correction "
                         f"length {fcp.length!r} mm: the profile was planned for another toolpath")
