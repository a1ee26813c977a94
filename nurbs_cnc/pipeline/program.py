"""A run's inputs, made ready once: the toolpath with its arc-length table and feed correction
polynomial (Sec. 3.5, 4.2.2), the machine, and the scheduled feed profile (Sec. 4.4-4.5).

The graph does the same steps in its nodes (fitter: :func:`prepare_toolpath`; feed_scheduler:
:func:`schedule_feed`), so both start from identical documents. This is where a toolpath document
is unpacked into the core objects the algorithms take (DoubleSpline, ArcLengthTable,
FeedCorrectionPolynomial).
"""
from __future__ import annotations

from dataclasses import dataclass

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import FeedLimits, FeedProfile
from nurbs_cnc.core.feed.constraints import ConstraintCurve
from nurbs_cnc.core.feed.program_schedule import ProgramScheduleResult, schedule_program
from nurbs_cnc.core.feed.schedule import schedule_toolpath, toolpath_constraint_curve
from nurbs_cnc.core.interpolation.fcp import FeedCorrectionPolynomial
from nurbs_cnc.core.interpolation.interpolator import Interpolator
from nurbs_cnc.core.machine import Machine, load_machine
from nurbs_cnc.core.program import Program
from nurbs_cnc.io.toolpath_document import ToolpathDocument, attach_feed_correction
from nurbs_cnc.pipeline.config import RunConfig

__all__ = ["RunProgram", "feed_constraint_curve", "feed_correction_of", "feed_limits", "interpolator_of",
           "prepare_program", "prepare_toolpath", "schedule_feed", "schedule_program_feed"]

@dataclass(frozen=True)
class RunProgram:
    """What the interpolator needs: toolpath (with ``feed_correction``), its FCP, the profile."""

    toolpath: ToolpathDocument
    fcp: FeedCorrectionPolynomial
    profile: FeedProfile
    machine: Machine
    schedule: dict          # ScheduleResult.summary() (or {} for a given profile)


def feed_correction_of(toolpath: ToolpathDocument) -> FeedCorrectionPolynomial:
    fcp = toolpath.feed_correction_polynomial()
    if fcp is None:
        raise InputError(f"toolpath {toolpath.source.get('id')!r} has no feed_correction section; "
                         "attach one with attach_feed_correction (the fitter node does)")
    return fcp


def prepare_toolpath(toolpath: ToolpathDocument, eps_mse: float = 1e-12,
                     arc_length_eps: float | None = None, *, loosen: bool = False) -> ToolpathDocument:
    """The run's policy over :func:`~nurbs_cnc.io.toolpath_document.attach_feed_correction`: a
    missing arc-length table is computed (at ``arc_length_eps``, default min(eps_MSE, 1e-8)) and
    an FCP already in the document is kept, so the graph and the offline chain start from the
    same document.

    ``loosen``: where the table cannot support ``eps_mse`` the FCP takes the tightest eps it does
    (its ``eps_mse`` says which) instead of raising: a converged fit is not thrown away for it."""
    return attach_feed_correction(toolpath, eps_mse, keep_existing=True, loosen=loosen,
                                  arc_length_eps=arc_length_eps if arc_length_eps is not None else min(eps_mse, 1e-8))


def interpolator_of(document: ToolpathDocument, method: str = "fcp", *, eps_mse: float | None = None,
                    taylor_order: int = 2) -> Interpolator:
    """The :class:`~nurbs_cnc.core.interpolation.Interpolator` of a toolpath document.

    For ``fcp`` the document's ``feed_correction`` section is used unless ``eps_mse`` asks for
    a new fit. Raises InputError when the document carries no arc-length table.
    """
    if document.arc_length is None:
        raise InputError("the toolpath document has no arc_length table (u_i, s_i); add it before "
                         "interpolating (ToolpathDocument.with_arc_length(eps))")
    fcp = None
    if method == "fcp" and eps_mse is None:
        fcp = document.feed_correction_polynomial()
        if fcp is None:
            raise InputError("the toolpath document has no feed_correction section; pass eps_mse to fit one")
    return Interpolator(document.spline(), document.arc_length, method, fcp=fcp, eps_mse=eps_mse,
                        taylor_order=taylor_order)


def feed_limits(machine: Machine, config: RunConfig) -> FeedLimits:
    """``config``'s limits on ``machine``; unset ones from its drives (FeedLimits.for_machine)."""
    return FeedLimits.for_machine(machine, v_max=config.v_max, a_max=config.a_max, j_max=config.j_max,
                                  chord_error=config.chord_error, k_star=config.k_star,
                                  thesis_curve=config.thesis_curve)


def schedule_feed(toolpath: ToolpathDocument, machine: Machine, config: RunConfig):
    """The feed core's schedule of ``toolpath`` on ``machine`` under ``config``'s limits
    (ScheduleResult; nurbs_cnc.core.feed.schedule)."""
    if not isinstance(machine, Machine):
        raise InputError(f"schedule_feed needs a Machine (nurbs_cnc.core.machine.load_machine), "
                         f"got {type(machine).__name__}")
    return schedule_toolpath(toolpath.spline(), toolpath.arc_length, machine, feed_limits(machine, config),
                             profile=config.profile, branch=config.branch, step=config.curve_step)


def feed_constraint_curve(toolpath: ToolpathDocument, machine: Machine, limits: FeedLimits, *,
                          branch: str = "auto") -> ConstraintCurve:
    """The constraint curve (Fig. 4.16) a feed profile of ``toolpath`` is planned under on
    ``machine`` with ``limits`` (nurbs_cnc.core.feed.schedule.toolpath_constraint_curve)."""
    return toolpath_constraint_curve(toolpath.spline(), toolpath.arc_length, machine, limits, branch=branch)


def schedule_program_feed(program: Program, machine: Machine | str, config: RunConfig) -> ProgramScheduleResult:
    """The feed core's schedule of a whole part program (segments, junctions, rapids) on
    ``machine`` under ``config``'s limits (nurbs_cnc.core.feed.program_schedule)."""
    machine = machine if isinstance(machine, Machine) else load_machine(machine)
    return schedule_program(program, machine, feed_limits(machine, config), profile=config.profile,
                            branch=config.branch)


def prepare_program(toolpath: ToolpathDocument, config: RunConfig, profile: FeedProfile | None = None,
                    machine: Machine | None = None) -> RunProgram:
    """Attach the FCP (if missing) and schedule the feed (unless ``profile`` is given), on
    ``machine`` (default: loaded from ``config.machine``; the program carries it on)."""
    if not isinstance(toolpath, ToolpathDocument):
        raise InputError(f"prepare_program needs a ToolpathDocument, got {type(toolpath).__name__}")
    machine = load_machine(config.machine, reuse=machine)
    doc = prepare_toolpath(toolpath, config.eps_mse, loosen=True)
    fcp = feed_correction_of(doc)
    if profile is None:
        result = schedule_feed(doc, machine, config)
        profile, summary = result.profile, result.summary()
    else:
        summary = {}
    check_lengths(profile, fcp)
    return RunProgram(doc, fcp, profile, machine, summary)


def check_lengths(profile: FeedProfile, fcp: FeedCorrectionPolynomial, rtol: float = 1e-9) -> None:
    if abs(profile.length - fcp.length) > rtol * max(1.0, fcp.length):
        raise InputError(f"feed profile length {profile.length!r} mm differs from the toolpath's feed correction "
                         f"length {fcp.length!r} mm: the profile was planned for another toolpath")
