"""Metrics on analytic runs: known offsets, lags, overshoots, limit violations, feed fluctuation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from nurbs_cnc.analysis.data import RunData
from nurbs_cnc.analysis.metrics import axis_derivatives, compute_metrics, limit_violations
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import ConstraintCurve, FeedScheduler
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.io.feed_document import FeedDocument

XY = load_machine("xy_table")
TS = XY.sample_time
VERTICAL = np.array([0.0, 0.0, 1.0])


def xy_data(t, ref, act, ref_velocity=None, **kwargs) -> RunData:
    """RunData of an X-Y run from reference / actual positions (N, 2) [mm]."""
    n = t.size
    ref_velocity = np.gradient(ref, TS, axis=0) if ref_velocity is None else ref_velocity
    pad = np.zeros((n, 1))
    return RunData(machine=XY, time=t, axis_reference=ref, axis_reference_velocity=ref_velocity,
                   axis_reference_acceleration=np.gradient(ref_velocity, TS, axis=0), actual=act,
                   effort=np.zeros((n, 2)), tool_reference=np.hstack([ref, pad]),
                   tool_reference_axis=np.tile(VERTICAL, (n, 1)), tool_position=np.hstack([act, pad]),
                   tool_axis=np.tile(VERTICAL, (n, 1)), **kwargs)


def samples(duration: float) -> np.ndarray:
    return np.arange(int(round(duration / TS)) + 1) * TS


def test_radial_offset_on_a_circle_is_the_contour_error_and_the_axis_errors():
    t = samples(1.0)
    theta = np.pi * t                                 # half a turn, counter-clockwise
    R, delta = 50.0, 0.01
    ring = np.column_stack([np.cos(theta), np.sin(theta)])
    ref = 150.0 + R * ring
    act = 150.0 + (R + delta) * ring
    velocity = R * np.pi * np.column_stack([-np.sin(theta), np.cos(theta)])
    m = compute_metrics(xy_data(t, ref, act, velocity))
    base = m.base
    # E = -delta (cos, sin): |E_x| peaks at theta = 0, |E_y| at theta = pi/2 (both sampled)
    assert base["axis_tracking_error"]["x"]["max"] == pytest.approx(delta, rel=1e-9)
    assert base["axis_tracking_error"]["y"]["max"] == pytest.approx(delta, rel=1e-9)
    assert base["axis_tracking_error"]["x"]["rms"] == pytest.approx(delta * np.sqrt(np.mean(np.cos(theta) ** 2)),
                                                                    rel=1e-9)
    assert m.peak_times["axis_tracking_error"]["y"] == pytest.approx(0.5, abs=TS)
    # Eq. 4.95 with the exact tangent: -E_x sin(phi) + E_y cos(phi) = delta everywhere
    assert base["contour_error_eq_4_95_mm_max"] == pytest.approx(delta, rel=1e-9)
    # the outer point on a vertex' ray is delta from the inscribed polyline
    assert base["contour_error_mm_max"] == pytest.approx(delta, rel=1e-6)
    assert base["tool_tip_tracking_error_mm"]["max"] == pytest.approx(delta, rel=1e-9)
    assert m.violations == ()


def test_lag_along_a_line_is_tracking_error_but_no_contour_error():
    F, tau = 100.0, 0.004                                # mm/s, s
    direction = np.array([0.6, 0.8])
    t = samples(0.5)
    ref = 100.0 + F * t[:, None] * direction
    act = 100.0 + F * np.maximum(t - tau, 0.0)[:, None] * direction
    m = compute_metrics(xy_data(t, ref, act, np.tile(F * direction, (t.size, 1))))
    base = m.base
    assert base["axis_tracking_error"]["x"]["max"] == pytest.approx(F * tau * 0.6, rel=1e-9)
    assert base["axis_tracking_error"]["y"]["max"] == pytest.approx(F * tau * 0.8, rel=1e-9)
    assert base["tool_tip_tracking_error_mm"]["max"] == pytest.approx(F * tau, rel=1e-9)
    assert base["contour_error_eq_4_95_mm_max"] < 1e-12
    assert base["contour_error_mm_max"] < 1e-9
    assert base["final_tool_tip_error_mm"] == pytest.approx(F * tau, rel=1e-9)


def test_overshoot_at_the_end_point_gives_error_distance_and_settling_time():
    t = samples(1.0)
    T, A, w = 0.5, 0.02, 0.2
    ramp = np.where(t < T, 0.5 * (1 - np.cos(np.pi * t / T)), 1.0)       # 100 -> 110 mm in x
    ref = np.column_stack([100.0 + 10.0 * ramp, np.full(t.size, 50.0)])
    bump = np.where((t > T) & (t < T + w), A * np.sin(np.pi * (t - T) / w) ** 2, 0.0)
    act = ref + np.column_stack([bump, np.zeros(t.size)])
    m = compute_metrics(xy_data(t, ref, act), settle_tolerance_mm=1e-3)
    assert m.base["axis_tracking_error"]["x"]["max"] == pytest.approx(A, rel=1e-9)
    assert m.peak_times["axis_tracking_error"]["x"] == pytest.approx(T + w / 2, abs=TS / 2)
    # beyond the end point of the path: the distance is the overshoot
    assert m.base["contour_error_mm_max"] == pytest.approx(A, rel=1e-9)
    # inside 1 um once sin^2 < 1e-3 / A on the way down
    settled = T + w * (1 - math.asin(math.sqrt(1e-3 / A)) / math.pi)
    assert m.cycle.reference_motion_s == pytest.approx(T, abs=TS)
    assert m.cycle.settling_s == pytest.approx(settled - T, abs=TS)
    never = compute_metrics(xy_data(t, ref, ref + np.array([0.01, 0.0])), settle_tolerance_mm=1e-3)
    assert never.cycle.settling_s is None


def test_jerk_and_velocity_violations_are_reported_with_axis_time_and_value():
    t = samples(0.5)
    amplitude, omega = 1.0, 2 * np.pi * 8.0
    x = 150.0 + amplitude * np.sin(omega * t)            # v 50 mm/s, a 2.5e3 mm/s^2, j 1.27e5 mm/s^3 > 1e5
    V = 400.0                                            # > 338.67 mm/s on y during [0.2, 0.3]
    y = 100.0 + V * np.clip(t - 0.2, 0.0, 0.1)
    q = np.column_stack([x, y])
    found = limit_violations(q, XY)
    # third difference of a sine: -A (2 sin(w Ts / 2) / Ts)^3 cos(w t_k+1/2), exact
    d = axis_derivatives(q, TS)
    predicted = -amplitude * (2 * np.sin(omega * TS / 2) / TS) ** 3 * np.cos(omega * d.t_j)
    np.testing.assert_allclose(d.j[:, 0], predicted, rtol=1e-6, atol=1e-6 * np.abs(predicted).max())
    jerk = [v for v in found if v.kind == "jerk" and v.axis == "x"]
    over = np.abs(predicted) > XY.axis("x").jerk
    runs = int(np.sum(np.diff(np.concatenate(([0], over.astype(int)))) == 1))
    assert len(jerk) == runs == 9 and sum(v.samples for v in jerk) == int(over.sum())   # around t = n / 16 s
    for v in jerk:
        assert v.limit == 1e5 and v.unit == "mm/s^3"
        inside = (d.t_j >= v.t_start - 1e-12) & (d.t_j <= v.t_end + 1e-12)
        assert inside.sum() == v.samples
        assert v.peak == pytest.approx(predicted[inside][np.argmax(np.abs(predicted[inside]))], rel=1e-6)
        # the peak lies where cos(w t) = +-1, i.e. t = n pi / w
        # (the first jerk sample is at t = 1.5 Ts)
        assert min(abs(v.t_peak - n * np.pi / omega) for n in range(9)) <= 1.5 * TS + 1e-12
        assert v.t_start <= v.t_peak <= v.t_end
    velocity = [v for v in found if v.kind == "velocity"]
    assert [(v.axis, v.limit) for v in velocity] == [("y", 338.67)]
    assert velocity[0].peak == pytest.approx(V, rel=1e-9)
    assert velocity[0].t_start == pytest.approx(0.201, abs=1e-9) and velocity[0].t_end == pytest.approx(0.299, abs=1e-9)
    assert not [v for v in found if v.kind == "acceleration" and v.axis == "x"]
    # the same peaks and counts as the pipeline's limit summary
    m = compute_metrics(xy_data(t, q, q))
    summary = m.base["limits_actual"]
    assert summary["x"]["jerk"]["max"] == pytest.approx(max(abs(v.peak) for v in jerk), rel=1e-12)
    assert summary["x"]["jerk"]["samples_over"] == sum(v.samples for v in jerk)
    assert summary["y"]["velocity"]["samples_over"] == velocity[0].samples


def test_limit_tolerance_separates_a_hair_over_from_a_violation():
    """A ramp at 0.5 % over the y velocity limit passes the default 1 % tolerance, one at 3 % over
    does not; with no tolerance both count. The limits table keeps the exact peaks either way."""
    t = samples(0.4)
    limit = XY.axis("y").velocity
    y = 100.0 + np.where(t < 0.2, 1.005 * limit * t, 1.005 * limit * 0.2 + 1.03 * limit * (t - 0.2))
    q = np.column_stack([np.full(t.size, 150.0), y])
    strict = [v for v in limit_violations(q, XY) if v.kind == "velocity"]
    assert [round(v.ratio, 6) for v in strict] == [1.03]    # one run: 1.005 then 1.03, peak 1.03
    assert strict[0].t_start == pytest.approx(TS, abs=1e-12)
    tolerant = [v for v in limit_violations(q, XY, tolerance_pct=1.0) if v.kind == "velocity"]
    # from the central difference across the kink (1.0175 x the limit) on
    assert len(tolerant) == 1 and tolerant[0].t_start == pytest.approx(0.2, abs=1e-9)
    assert not [v for v in limit_violations(q, XY, tolerance_pct=3.5) if v.kind == "velocity"]

    def velocity(m):
        return [v for v in m.violations if v.kind == "velocity"]

    m = compute_metrics(xy_data(t, q, q))
    assert m.limit_tolerance_pct == 1.0 and velocity(m) == tolerant
    assert m.base["limits_actual"]["y"]["velocity"]["ratio"] == pytest.approx(1.03, rel=1e-9)
    assert velocity(compute_metrics(xy_data(t, q, q), limit_tolerance_pct=0.0)) == strict
    for bad in (-1.0, float("nan"), "1"):
        with pytest.raises(InputError, match="limit tolerance must be a finite percentage >= 0"):
            limit_violations(q, XY, tolerance_pct=bad)


def test_stroke_violation_names_the_bound():
    t = samples(0.2)
    x = 295.0 + 50.0 * t                                 # passes 300 mm at t = 0.1
    q = np.column_stack([x, np.full(t.size, 10.0)])
    strokes = [v for v in limit_violations(q, XY) if v.kind == "stroke"]
    assert len(strokes) == 1
    v = strokes[0]
    assert (v.axis, v.limit) == ("x", 300.0)
    assert v.t_start == pytest.approx(0.101, abs=1e-9) and v.t_end == pytest.approx(0.2, abs=1e-9)
    assert v.peak == pytest.approx(305.0)


def line_run(perturbation=None):
    """A line at a limited-jerk feed, positions uniformly parameterized by the displacement."""
    S = 60.0
    curve = ConstraintCurve.from_feed(np.linspace(0.0, S, 201), np.full(201, 100.0), 2000.0, 4e4, TS)
    profile = FeedScheduler().plan(curve).profile
    t = samples(profile.duration + 0.05)
    s = profile.s(t)
    along = s if perturbation is None else s + perturbation(t)
    direction = np.array([0.8, 0.6])
    ref = 50.0 + along[:, None] * direction
    return xy_data(t, ref, ref.copy(), s=s, feed=FeedDocument(profile=profile)), profile


def test_feed_fluctuation_of_a_uniformly_parameterized_line_is_zero():
    data, profile = line_run()
    m = compute_metrics(data)
    f = m.feed.to_dict()
    assert f["reference"]["max_percent"] < 1e-8
    assert f["actual"]["max_percent"] < 1e-8
    assert f["reference_cruise"]["samples"] > 100
    assert f["reference"]["reference_feed_mm_s"] == pytest.approx(100.0, rel=1e-6)
    assert m.cycle.programmed_s == profile.duration
    assert abs(m.cycle.reference_motion_s - profile.duration) <= TS


def test_feed_fluctuation_of_a_perturbed_line_is_the_perturbation_rate():
    eps, Omega = 1e-3, 2 * np.pi * 20.0                  # 1 um at 20 Hz on top of s(t)
    data, profile = line_run(lambda t: eps * np.sin(Omega * t))
    cruise = compute_metrics(data).feed.to_dict()["reference_cruise"]
    # central difference of eps sin(W t): eps sin(W Ts) / Ts cos(W t); percent of the 100 mm/s cruise
    expected = 100.0 * eps * np.sin(Omega * TS) / TS / 100.0
    assert cruise["max_percent"] == pytest.approx(expected, rel=2e-3)


def test_real_time_factor_from_receive_times():
    t = samples(0.3)
    ref = np.column_stack([100.0 + 10 * t, np.full(t.size, 50.0)])
    m = compute_metrics(xy_data(t, ref, ref, wall_time=1000.0 + t / 2.5))
    assert m.realtime.factor == pytest.approx(2.5, rel=1e-9)
    assert m.realtime.max_step_wall_s == pytest.approx(TS / 2.5, rel=1e-6)
    assert compute_metrics(xy_data(t, ref, ref)).realtime is None


def test_bad_input_names_the_array_and_the_shape():
    t = samples(0.01)
    ref = np.zeros((t.size, 2))
    with pytest.raises(InputError, match=r"actual must have shape \(11, 2\).*got \(11, 3\)"):
        xy_data(t, ref, np.zeros((t.size, 3)))
    with pytest.raises(InputError, match="at least 4 samples"):
        compute_metrics(xy_data(t[:3], ref[:3] + 1.0, ref[:3] + 1.0))
    with pytest.raises(InputError, match=r"shape \(N >= 4, n_axes\)"):
        axis_derivatives(np.zeros(5), TS)
    data = xy_data(t, ref + np.arange(t.size)[:, None], ref + np.arange(t.size)[:, None])
    m = compute_metrics(data)
    assert m.feed is None and any("no feed profile" in n for n in m.notes)
