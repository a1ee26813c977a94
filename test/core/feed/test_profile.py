"""FeedProfile: exact derivatives, rest outside [0, T], inverse t(s), sampling, exact dict round trip."""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, quad

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.feed import ConstraintCurve, FeedProfile, FeedScheduler


@pytest.fixture(scope="module", params=["limited-jerk", "smooth"])
def profile(request) -> FeedProfile:
    s = np.linspace(0.0, 120.0, 1201)
    feed = 150.0 - 100.0 * np.exp(-((s - 60.0) / 8.0) ** 2)
    return FeedScheduler(request.param).plan(ConstraintCurve.from_feed(s, feed, 2000.0, 2.0e4)).profile


def test_derivatives_are_consistent(profile):
    """f integrates to s (quad per piece), a and j are the finite differences of f and a."""
    breaks = profile.breaks
    total = sum(quad(profile.f, a, b, epsabs=1e-12, epsrel=1e-13)[0] for a, b in zip(breaks[:-1], breaks[1:]))
    assert total == pytest.approx(profile.length, rel=1e-11)
    t = np.linspace(0.0, profile.duration, 400001)
    s, f, a, j = profile.evaluate(t, 3)
    np.testing.assert_allclose(cumulative_trapezoid(f, t, initial=0.0), s, atol=1e-6)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(f, dt)[2:-2], a[2:-2], atol=2e-3 * np.abs(a).max() + 1.0)
    # Away from the jerk steps of the limited-jerk profile, j is the derivative of a.
    smooth = np.abs(j[2:] - j[:-2]) <= 0.05 * np.abs(j).max()
    diff = np.abs((a[2:] - a[:-2]) / (2 * dt) - j[1:-1])
    assert smooth.mean() > 0.9
    assert diff[smooth].max() <= 1e-3 * np.abs(j).max()


def test_rest_outside_and_end_state(profile):
    T, S = profile.duration, profile.length
    before = profile.evaluate(np.array([-1.0, -1e-9]), 3)
    after = profile.evaluate(np.array([T, T + 1e-9, T + 10.0]), 3)
    np.testing.assert_array_equal(before, 0.0)
    np.testing.assert_array_equal(after[0], S)
    np.testing.assert_array_equal(after[1:], 0.0)
    assert profile.s(T) == S and profile.f(T) == 0.0 and profile.s(0.0) == 0.0 and profile.f(0.0) == 0.0
    # The polynomial itself lands on S, not only the clamp.
    last = profile.coefficients[-1]
    tau = profile.breaks[-1] - profile.breaks[-2]
    assert np.polynomial.polynomial.polyval(tau, last) == pytest.approx(S, abs=1e-9)


def test_inverse_time_at(profile):
    t = np.linspace(0.0, profile.duration, 5001)
    s = profile.s(t)
    back = profile.time_at(s)
    np.testing.assert_allclose(profile.s(back), s, atol=1e-10)
    moving = profile.f(t) > 1e-3
    np.testing.assert_allclose(back[moving], t[moving], atol=1e-9)
    assert profile.time_at(profile.length) == profile.duration
    assert profile.time_at(0.0) == 0.0
    with pytest.raises(DomainError, match=r"s\[1\]"):
        profile.time_at([1.0, profile.length + 1.0])


def test_sample_sequence(profile):
    Ts = 0.001
    t, s = profile.sample(Ts)
    assert t[0] == 0.0 and t[-1] >= profile.duration and t[-1] - Ts < profile.duration
    assert s[0] == 0.0 and s[-1] == profile.length
    assert np.all(np.diff(s) >= 0.0)


def test_dict_round_trip_is_exact(profile):
    text = json.dumps(profile.to_dict())
    back = FeedProfile.from_dict(json.loads(text))
    np.testing.assert_array_equal(back.breaks, profile.breaks)
    np.testing.assert_array_equal(back.coefficients, profile.coefficients)
    assert back.length == profile.length and back.duration == profile.duration and back.shape == profile.shape
    assert back.segments == profile.segments
    t = np.linspace(-0.1, profile.duration + 0.1, 3001)
    np.testing.assert_array_equal(back.evaluate(t, 3), profile.evaluate(t, 3))


def test_segments_tile_the_profile(profile):
    segments = profile.segments
    assert segments[0].t0 == 0.0 and segments[0].s0 == 0.0 and segments[0].f0 == 0.0
    assert segments[-1].t1 == pytest.approx(profile.duration, abs=1e-12)
    assert segments[-1].s1 == pytest.approx(profile.length, abs=1e-9)
    for a, b in zip(segments[:-1], segments[1:]):
        assert a.t1 == pytest.approx(b.t0, abs=1e-12) and a.s1 == pytest.approx(b.s0, abs=1e-9)
        assert a.f1 == pytest.approx(b.f0, abs=1e-9)
    for seg in segments:
        if seg.kind == "cruise":
            assert seg.f0 == pytest.approx(seg.f1)
        else:
            assert (seg.f1 > seg.f0) == (seg.kind == "accel")


@pytest.mark.parametrize("breaks,coefficients,word", [
    ([0.0, 1.0, 1.0], [[0, 1], [1, 1]], r"breaks\[2\]"),
    ([0.5, 1.0], [[0, 1]], r"breaks\[0\]"),
    ([0.0, 1.0], [[0, float("nan")]], "finite"),
    ([0.0, 1.0], [[0, 1], [1, 1]], "shape"),
    ([0.0, 1.0], [[0, 1, 0, 0, 0, 0, 0]], "shape"),
])
def test_bad_profile_input(breaks, coefficients, word):
    with pytest.raises(InputError, match=word):
        FeedProfile(breaks, coefficients)


def test_bad_evaluation_and_dict_input(profile):
    with pytest.raises(InputError, match="NaN"):
        profile.s([0.0, float("nan")])
    with pytest.raises(InputError, match="Ts"):
        profile.sample(0.0)
    raw = profile.to_dict()
    raw["duration"] = raw["duration"] + 1.0
    with pytest.raises(InputError, match="duration"):
        FeedProfile.from_dict(raw)
    raw = profile.to_dict()
    raw["segments"][0]["kind"] = "hover"
    with pytest.raises(InputError, match=r"segments\[0\].kind"):
        FeedProfile.from_dict(raw)
    with pytest.raises(InputError, match="lacks 'breaks'"):
        FeedProfile.from_dict({"coefficients": [], "length": 1.0})
