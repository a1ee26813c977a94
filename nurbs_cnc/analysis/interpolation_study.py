"""The interpolation study of thesis Table 4.1: feed fluctuation and per-step cost of each
interpolation method on one toolpath (``nurbs-cnc interpolate`` prints it).

    report = interpolation_study(document, ("natural", "taylor2", "fcp"), feed=50.0)
    report["results"][i]["max_percent"], ...["per_step_us"]

The toolpath is interpolated along a constant-feed, limited-jerk displacement profile (the
Table 4.1 set-up: 50 mm/s, A = 4905 mm/s^2, J = 5e4 mm/s^3, Ts = 1 ms); the fluctuation is
that of Eq. 4.93-4.94. For ``fcp`` the document's feed_correction section is used unless
``eps_mse`` asks for a new fit (without either it is fitted at 1e-12).
"""
from __future__ import annotations

import math
import time

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed.constraints import ConstraintCurve
from nurbs_cnc.core.feed.planner import FeedScheduler
from nurbs_cnc.core.interpolation import FeedCorrectionPolynomial, Interpolator, fit_feed_correction
from nurbs_cnc.core.machine import DEFAULT_SAMPLE_TIME

__all__ = ["DEFAULT_EPS_MSE", "METHODS", "interpolation_study"]

METHODS = ("natural", "taylor1", "taylor2", "taylor-knots", "fcp")
DEFAULT_EPS_MSE = 1e-12


def _per_step_time(stepper, s) -> float:
    """Mean wall time of one ``stepper.step`` over the sequence (the node's per-tick cost), s."""
    values = s.tolist()
    step = stepper.step
    started = time.perf_counter()
    for x in values:
        step(x)
    return (time.perf_counter() - started) / len(values)


def _feed_correction(document, spline, table, eps_mse):
    """The FCP and where it came from: the document's, or fitted here."""
    if eps_mse is None and document.feed_correction is not None:
        return FeedCorrectionPolynomial.from_dict(document.feed_correction), "document"
    started = time.perf_counter()
    fcp = fit_feed_correction(spline.tool_tip, table, DEFAULT_EPS_MSE if eps_mse is None else eps_mse)
    return fcp, f"fitted here in {time.perf_counter() - started:.3g} s"


def interpolation_study(document, methods=METHODS, *, eps_mse=None, feed=50.0, amax=4905.0, jmax=5.0e4,
                        Ts=DEFAULT_SAMPLE_TIME) -> dict:
    """The study of ``document`` (a toolpath document with its arc-length table) as a JSON-ready
    mapping: feed [mm/s], amax [mm/s^2], jmax [mm/s^3], Ts [s], eps_mse [u^2] of a new FCP."""
    for value, name in ((feed, "feed"), (amax, "amax"), (jmax, "jmax"), (Ts, "Ts")) + (
            ((eps_mse, "eps_mse"),) if eps_mse is not None else ()):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    table = document.arc_length
    if table is None:
        raise InputError("the toolpath document has no arc_length table (u_i, s_i): the interpolators need it "
                         "(add it with ToolpathDocument.with_arc_length(eps), e.g. eps = 1e-12)")
    spline = document.spline()
    S = table.length
    plan = FeedScheduler().plan(ConstraintCurve.from_feed([0.0, S], [feed, feed], amax, jmax, Ts=Ts))
    _, s = plan.profile.sample(Ts)
    fcp, fcp_source = _feed_correction(document, spline, table, eps_mse) if "fcp" in methods else (None, None)
    rows = []
    for method in methods:
        interpolator = Interpolator(spline, table, method, fcp=fcp if method == "fcp" else None)
        result = interpolator.interpolate(s)
        stats = result.fluctuation(Ts, reference_feed=feed)
        row = {
            "method": method,
            "status": result.status.value,
            "max_percent": stats.max_percent,
            "mean_percent": stats.mean_percent,
            "worst_sample": stats.worst_sample,
            "per_step_us": 1e6 * _per_step_time(interpolator.stepper(), s),
            "vectorized_ns_per_sample": 1e9 * result.time_per_sample if method in ("natural", "fcp") else None,
            "end_gap_u": result.end_gap,
            "clamped_steps": result.clamped_steps,
        }
        if method == "fcp":
            row.update(segments=fcp.n_segments, eps_mse=fcp.eps_mse, fcp_source=fcp_source)
        rows.append(row)
    return {
        "source": document.source,
        "length_mm": S,
        "samples": int(s.size),
        "duration_s": plan.profile.duration,
        "Ts_s": Ts,
        "feed_mm_s": feed,
        "A_max_mm_s2": amax,
        "J_max_mm_s3": jmax,
        "results": rows,
    }
