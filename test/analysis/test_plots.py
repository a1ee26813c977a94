"""The display envelope of long lines keeps every extreme."""
from __future__ import annotations

import numpy as np

from nurbs_cnc.analysis.plots import _envelope


def test_envelope_keeps_extremes_in_time_order():
    rng = np.random.default_rng(5)
    t = np.arange(100_003) * 1e-3
    y = rng.normal(size=t.size)
    y[54_321] = 40.0                                     # a single-sample spike (a limit violation)
    te, ye = _envelope(t, y, points=1000)
    assert te.size <= 2 * 1000 + 2
    assert np.all(np.diff(te) >= 0)
    assert ye.max() == 40.0 and te[np.argmax(ye)] == t[54_321]
    assert ye.min() == y.min()
    # every bucket's extremes survive: the envelope's max over any bucket equals the data's
    width = t.size // 1000
    for b in (0, 517, 999):
        chunk = slice(b * width, (b + 1) * width)
        inside = (te >= t[chunk][0]) & (te <= t[chunk][-1])
        assert ye[inside].max() == y[chunk].max() and ye[inside].min() == y[chunk].min()
    short_t, short_y = _envelope(t[:100], y[:100], points=1000)
    assert np.array_equal(short_t, t[:100]) and np.array_equal(short_y, y[:100])
