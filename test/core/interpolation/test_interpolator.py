"""The one Interpolator interface: every method ends exactly at s = S, stays in [u_0, u_m], does not
stall, and its per-step evaluator gives the same u(k) as the whole-sequence call."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.geometry import NurbsCurve
from nurbs_cnc.core.geometry.arclength import arc_length
from nurbs_cnc.core.geometry.double_spline import DoubleSpline
from nurbs_cnc.core.interpolation import (
    METHODS,
    InterpolationStatus,
    Interpolator,
    displacement_from_feed,
    fit_feed_correction,
)


@pytest.fixture(scope="module")
def fan_fcp(fan_toolpath):
    curve, table = fan_toolpath
    return fit_feed_correction(curve, table, 1e-10)


@pytest.fixture(scope="module")
def runs(fan_toolpath, fan_fcp, fan_displacement):
    curve, table = fan_toolpath
    s = fan_displacement[::5].copy()                 # 5 ms steps keep the Taylor loops short here
    s[-1] = table.length
    out = {}
    for method in METHODS:
        interpolator = Interpolator(curve, table, method, fcp=fan_fcp)
        out[method] = (interpolator, interpolator.interpolate(s))
    return s, out


@pytest.mark.parametrize("method", METHODS)
def test_ends_exactly_at_S_within_the_domain_without_stalling(runs, fan_toolpath, method):
    curve, table = fan_toolpath
    s, out = runs
    _, result = out[method]
    u0, um = curve.domain
    assert result.u[0] == u0 and result.u[-1] == um
    assert result.u.min() >= u0 and result.u.max() <= um
    moving = np.diff(s) > 0
    du = np.diff(result.u)
    assert np.all(du[moving][: -max(1, result.clamped_steps)] > 0)   # advances on every moving step
    assert np.all(du >= 0)
    assert np.array_equal(result.position, curve(result.u))
    assert np.abs(result.position[-1] - curve(um)).max() == 0.0


@pytest.mark.parametrize("method", METHODS)
def test_per_step_evaluator_gives_the_same_u(runs, method):
    s, out = runs
    interpolator, result = out[method]
    stepper = interpolator.stepper()
    per_step = np.array([stepper.step(x) for x in s.tolist()])
    assert np.array_equal(per_step, result.u)
    stepper.reset()
    assert np.array_equal([stepper.step(x) for x in s[:50].tolist()], result.u[:50])


def test_status_reports_how_the_run_ended(runs, fan_toolpath):
    s, out = runs
    assert out["natural"][1].status is InterpolationStatus.OK
    assert out["fcp"][1].status is InterpolationStatus.OK
    for method in ("taylor1", "taylor2", "taylor-knots"):
        result = out[method][1]
        assert result.status in (InterpolationStatus.END_CORRECTED, InterpolationStatus.CLAMPED)
        assert (result.status is InterpolationStatus.CLAMPED) == (result.clamped_steps > 0)
    curve, table = fan_toolpath
    short = Interpolator(curve, table, "natural").interpolate(s[: s.size // 2])
    assert short.status is InterpolationStatus.INCOMPLETE and short.u[-1] < curve.domain[1]


def test_feed_sequence_input_is_eq_4_2(fan_toolpath, fan_fcp):
    curve, table = fan_toolpath
    Ts = 1e-3
    V = np.full(int(table.length / (50 * Ts)), 50.0)
    s = displacement_from_feed(V, Ts)
    assert s[0] == 0.0 and np.allclose(np.diff(s), 50 * Ts)
    by_feed = Interpolator(curve, table, "fcp", fcp=fan_fcp).interpolate(feed=V, Ts=Ts)
    by_s = Interpolator(curve, table, "fcp", fcp=fan_fcp).interpolate(s)
    assert np.array_equal(by_feed.u, by_s.u)
    with pytest.raises(DomainError, match="past the end of the path"):
        Interpolator(curve, table, "natural").interpolate(feed=np.full(V.size * 2, 50.0), Ts=Ts)
    with pytest.raises(InputError, match=r"feed V\[3\]"):
        displacement_from_feed([1.0, 2.0, 3.0, -1.0], Ts)


def test_tool_pose_of_a_double_spline(spiral_toolpath):
    tip, table = spiral_toolpath
    # Upper spline: the tool tip raised by 10 mm along z plus a tilt in x, same knots.
    top = tip.with_control_points(tip.control_points + np.array([2.0, 0.0, 10.0]))
    spline = DoubleSpline(tip, top)
    s = np.linspace(0, table.length, 301)
    result = Interpolator(spline, table, "fcp", eps_mse=1e-10).interpolate(s)
    assert result.orientation.shape == (301, 3)
    assert np.allclose(np.linalg.norm(result.orientation, axis=1), 1.0, rtol=0, atol=1e-14)
    expected = top(result.u) - tip(result.u)
    assert np.allclose(result.orientation, expected / np.linalg.norm(expected, axis=1)[:, None], atol=1e-14)
    assert Interpolator(tip, table, "natural").interpolate(s).orientation is None


def test_interpolator_of_a_document_uses_the_feed_correction_section(spiral_toolpath):
    """The document side (io's attach_feed_correction, pipeline's interpolator_of) over the core
    Interpolator: the same u(s) as the FCP fitted directly to the table."""
    from nurbs_cnc.io.toolpath_document import ToolpathDocument, attach_feed_correction
    from nurbs_cnc.pipeline.program import interpolator_of

    tip, table = spiral_toolpath
    document = ToolpathDocument.from_spline(DoubleSpline(tip), source="spiral", arc_length=table)
    with pytest.raises(InputError, match="no feed_correction section"):
        interpolator_of(document, "fcp")
    fitted = ToolpathDocument.from_json(attach_feed_correction(document, 1e-12).to_json())
    interpolator = interpolator_of(fitted, "fcp")
    direct = fit_feed_correction(tip, table, 1e-12)
    s = np.linspace(0, table.length, 777)
    assert interpolator.fcp.n_segments == direct.n_segments
    assert np.array_equal(interpolator.parameters(s), direct(s))
    bare = ToolpathDocument.from_spline(DoubleSpline(tip), source="spiral")
    with pytest.raises(InputError, match="no arc_length table"):
        interpolator_of(bare, "natural")
    with pytest.raises(InputError, match="no arc_length table"):
        attach_feed_correction(bare)
    computed = attach_feed_correction(bare, 1e-12, arc_length_eps=table.eps)
    assert np.array_equal(computed.arc_length.s, table.s)
    assert computed.feed_correction == fitted.feed_correction
    assert attach_feed_correction(computed, 1e-8, keep_existing=True) is computed
    assert attach_feed_correction(computed, 1e-8).feed_correction != computed.feed_correction


def test_bad_inputs_are_named(fan_toolpath, fan_fcp):
    curve, table = fan_toolpath
    interpolator = Interpolator(curve, table, "fcp", fcp=fan_fcp)
    with pytest.raises(InputError, match=r"non-decreasing.*s\[2\]"):
        interpolator.interpolate([0.0, 2.0, 1.0])
    with pytest.raises(InputError, match=r"s\[1\] = nan"):
        interpolator.interpolate([0.0, np.nan])
    with pytest.raises(DomainError, match=r"s\[1\] = .* past the end"):
        interpolator.interpolate([0.0, table.length + 1.0])
    with pytest.raises(DomainError, match="before the start"):
        interpolator.interpolate([-1.0, 0.0])
    with pytest.raises(InputError, match="either the displacement"):
        interpolator.interpolate()
    with pytest.raises(InputError, match="Ts"):
        interpolator.interpolate(feed=[50.0])
    with pytest.raises(InputError, match="method must be one of"):
        Interpolator(curve, table, "spline")
    with pytest.raises(InputError, match="no arc-length table"):
        Interpolator(curve, None, "natural")
    with pytest.raises(InputError, match="needs the feed correction segments"):
        Interpolator(curve, table, "fcp")
    other = NurbsCurve(curve.control_points * 2, curve.knots, curve.degree)
    other_fcp = fit_feed_correction(other, arc_length(other, 1e-10), 1e-8)
    with pytest.raises(InputError, match="fitted to another table"):
        Interpolator(curve, table, "fcp", fcp=other_fcp)
    # Rounding past S is clipped, not refused.
    assert interpolator.interpolate([0.0, table.length * (1 + 1e-12)]).u[-1] == curve.domain[1]
