"""The Table 4.1 study as a library call (nurbs_cnc.analysis.interpolation_study), on an exact
quarter circle (rational quadratic NURBS, length 25 pi mm): the FCP holds the feed, Taylor's
second order does better than the natural interpolator, and the report carries its set-up."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.analysis.interpolation_study import METHODS, interpolation_study
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry import NurbsCurve, arc_length
from nurbs_cnc.core.geometry.double_spline import DoubleSpline
from nurbs_cnc.io.toolpath_document import ToolpathDocument


@pytest.fixture(scope="module")
def line():
    """A quarter circle of radius 50 mm, rational quadratic (u is not arc length)."""
    points = np.array([[50, 0, 0], [50, 50, 0], [0, 50, 0]], dtype=float)
    curve = NurbsCurve(points, [0, 0, 0, 1, 1, 1], 2, weights=[1, np.sqrt(0.5), 1])
    return ToolpathDocument.from_spline(DoubleSpline(curve), source="arc", arc_length=arc_length(curve, eps=1e-12))


def test_the_study_on_a_line(line):
    report = interpolation_study(line, METHODS, feed=50.0)
    assert report["length_mm"] == pytest.approx(25 * np.pi, abs=1e-9)
    assert (report["feed_mm_s"], report["A_max_mm_s2"], report["J_max_mm_s3"], report["Ts_s"]) == (50.0, 4905.0,
                                                                                                    5e4, 1e-3)
    rows = {r["method"]: r for r in report["results"]}
    assert set(rows) == set(METHODS)
    assert rows["fcp"]["max_percent"] < 1e-3 and rows["fcp"]["fcp_source"].startswith("fitted here")
    assert rows["taylor2"]["mean_percent"] <= rows["natural"]["mean_percent"]
    assert all(r["per_step_us"] > 0 for r in rows.values())


def test_bad_set_up_is_named(line):
    with pytest.raises(InputError, match="feed must be a finite number > 0, got 0.0"):
        interpolation_study(line, ("natural",), feed=0.0)
    with pytest.raises(InputError, match="no arc_length table"):
        interpolation_study(ToolpathDocument.from_spline(line.spline(), source="bare"), ("natural",))
