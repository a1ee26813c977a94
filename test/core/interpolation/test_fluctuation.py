"""Feed-fluctuation statistics, Eq. 4.93-4.94, on analytic motions."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.interpolation import feed_fluctuation


def test_straight_line_at_the_commanded_feed_does_not_fluctuate():
    Ts = 1e-3
    s = 50.0 * Ts * np.arange(1001)
    x = np.column_stack([0.6 * s, 0.8 * s])
    stats = feed_fluctuation(x, s, Ts)
    assert stats.reference_feed == pytest.approx(50.0, rel=1e-12)
    assert stats.max_percent < 1e-9 and stats.feed.shape == (999,)
    assert np.abs(stats.acceleration).max() < 1e-6 and stats.jerk.shape == (995,)


def test_circle_at_constant_speed_gives_the_chord_feed():
    # Eq. 4.93 measures the chord over 2 Ts: 2 R sin(V Ts / R) / (2 Ts), below V by (V Ts / R)^2 / 6.
    R, V, Ts = 5.0, 50.0, 1e-3
    k = np.arange(2001)
    phi = V * Ts * k / R
    x = np.column_stack([R * np.cos(phi), R * np.sin(phi)])
    s = V * Ts * k
    stats = feed_fluctuation(x, s, Ts)
    chord = R * np.sin(V * Ts / R) / Ts
    assert np.allclose(stats.feed, chord, rtol=1e-12)
    assert stats.mean_percent == pytest.approx(100 * (V - chord) / V, rel=1e-9)
    assert stats.worst_sample in range(1, 2000)


def test_percent_of_the_commanded_feed_with_a_known_error():
    # Positions run 1 % fast on a line while s follows a limited-jerk-like cubic start.
    Ts = 1e-3
    t = Ts * np.arange(400)
    s = 20.0 * t**2 + 10.0 * t**3
    x = np.column_stack([1.01 * s, np.zeros_like(s)])
    stats = feed_fluctuation(x, s, Ts, reference_feed=10.0)
    commanded = (s[2:] - s[:-2]) / (2 * Ts)
    assert np.allclose(stats.commanded, commanded, rtol=0, atol=1e-9)
    assert np.allclose(stats.percent, 100 * 0.01 * commanded / 10.0, rtol=1e-9)
    # Eq. 4.94 of a quadratic + cubic s: the central differences of the feed are exact for the
    # acceleration 1.01 (40 + 60 t) and the jerk 1.01 * 60.
    assert np.allclose(stats.acceleration, 1.01 * (40 + 60 * t[2:-2]), rtol=1e-6)
    assert np.allclose(stats.jerk, 1.01 * 60.0, rtol=1e-4)
    summary = stats.summary()
    assert summary["max_percent"] == stats.max_percent and summary["samples"] == 400


@pytest.mark.parametrize("args, message", [
    ((np.zeros((2, 2)), np.zeros(2), 1e-3), "at least 3 samples"),
    ((np.zeros((5, 2)), np.zeros(4), 1e-3), "one displacement per position"),
    ((np.zeros((5, 2)), np.zeros(5), 0.0), "Ts must be"),
    ((np.zeros((5, 2)), np.zeros(5), 1e-3), "does not move"),
    ((np.full((5, 2), np.nan), np.arange(5.0), 1e-3), "positions has a non-finite entry"),
])
def test_bad_input(args, message):
    with pytest.raises(InputError, match=message):
        feed_fluctuation(*args)
