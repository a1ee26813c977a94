"""The feed-fluctuation study of Sec. 4.7 (Table 4.1, Fig. 4.14) and the spiral's segments.

Set-up of Table 4.1: constant 50 mm/s, A = 4905 mm/s^2, J = 5e4 mm/s^3, Ts = 1 ms, limited-jerk
rest-to-rest profile (the feed engineer's planner), eps_S = 1e-12.

Two fans:

* the fitter's fan (``nurbs_cnc.examples.fan_toolpath``, the project's stand-in for the thesis' 89
  points) has turns of curvature ~29 1/mm. At 0.05 mm per step Eq. 4.93 then measures the chord over
  2 Ts, and even the exact arc-length interpolation "fluctuates" by ~10 % there. The methods are
  compared against the exact interpolation measured the same way (``reference_positions``);
* the fan-like rose of conftest.py has gentle turns (0.08 1/mm), on which Eq. 4.93 is compared with
  the commanded feed exactly as the thesis does.

Orderings asserted (Table 4.1): natural >> taylor1; taylor2 << taylor1; fcp(1e-8) >= fcp(1e-10) >>
fcp(1e-12); fcp(1e-12) ~ taylor2 (means within a factor 5); taylor-knots ~ taylor2. Not asserted:
taylor1 > fcp(1e-8) - on every toolpath here the 1e-8 polynomial (RMS error up to 1e-4 in u, i.e.
~0.06 mm along a 600 mm path) is worse than first-order Taylor (see the report in the test output).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from nurbs_cnc.core.interpolation import Interpolator, arc_length_inverse, feed_fluctuation, fit_feed_correction

FAN = dict(feed=50.0, A=4905.0, J=5.0e4, Ts=1e-3)       # Sec. 4.7, seed fan_toolpath.interpolation_study
SPIRAL = dict(feed=84.0, A=1000.0, J=1.0e4, Ts=1e-3)    # Sec. 4.7: tangential limits, peak feed of Fig. 4.21
CASES = (("natural", None), ("taylor1", None), ("taylor2", None), ("taylor-knots", None),
         ("fcp", 1e-8), ("fcp", 1e-10), ("fcp", 1e-12))


def _study(spline, table, s, feed, exact_reference: bool):
    reference = Interpolator(spline, table, "natural").exact_positions(s) if exact_reference else None
    rows = {}
    for method, eps in CASES:
        result = Interpolator(spline, table, method, eps_mse=eps).interpolate(s)
        stats = result.fluctuation(FAN["Ts"], feed, reference)
        key = method if eps is None else f"fcp({eps:g})"
        rows[key] = dict(max=stats.max_percent, mean=stats.mean_percent,
                         segments=result.details.get("segments"), status=result.status.value)
    floor = None
    if reference is not None:
        floor = feed_fluctuation(reference, s, FAN["Ts"], feed).max_percent
    return rows, floor


def _report(title, rows, floor=None):
    lines = [title] + [f"  {k:<13} max {v['max']:.4g} %  mean {v['mean']:.4g} %"
                       + (f"  ({v['segments']} segments)" if v["segments"] else "") for k, v in rows.items()]
    if floor is not None:
        lines.append(f"  exact interpolation under Eq. 4.93 vs the commanded feed: max {floor:.4g} %")
    print("\n".join(lines))


def _assert_table_4_1_ordering(rows):
    mean = {k: v["mean"] for k, v in rows.items()}
    peak = {k: v["max"] for k, v in rows.items()}
    assert mean["natural"] >= 10 * mean["taylor1"]                     # natural >> taylor1
    assert mean["taylor2"] * 5 <= mean["taylor1"]                      # 2nd order >> 1st order
    assert mean["fcp(1e-08)"] >= mean["fcp(1e-10)"] >= 3 * mean["fcp(1e-12)"]
    assert peak["fcp(1e-08)"] >= peak["fcp(1e-10)"] >= 3 * peak["fcp(1e-12)"]
    assert 0.2 <= mean["fcp(1e-12)"] / mean["taylor2"] <= 5.0          # fcp(1e-12) ~ taylor2
    assert 0.5 <= mean["taylor-knots"] / mean["taylor2"] <= 2.0
    segments = [rows[f"fcp({e:g})"]["segments"] for e in (1e-8, 1e-10, 1e-12)]
    assert segments == sorted(segments) and segments[0] < segments[-1]


@pytest.fixture(scope="module")
def fitters_fan_study(displacement):
    from nurbs_cnc.examples import fan_toolpath

    document = fan_toolpath.document()
    table = document.arc_length
    s = displacement(table.length, FAN["feed"], FAN["A"], FAN["J"], FAN["Ts"])
    return _study(document.spline(), table, s, FAN["feed"], exact_reference=True)


@pytest.fixture(scope="module")
def gentle_fan_study(fan_toolpath, fan_displacement):
    curve, table = fan_toolpath
    return _study(curve, table, fan_displacement, FAN["feed"], exact_reference=False)


def test_table_4_1_on_the_fitters_fan(fitters_fan_study):
    rows, floor = fitters_fan_study
    _report("fitter's fan, against the exact interpolation:", rows, floor)
    _assert_table_4_1_ordering(rows)
    # Eq. 4.93's own floor on turns of ~29 1/mm: the exact motion already deviates by > 1 %.
    assert floor > 1.0
    assert rows["natural"]["max"] >= 3 * rows["taylor1"]["max"]


def test_table_4_1_on_a_gentle_fan(gentle_fan_study):
    rows, _ = gentle_fan_study
    _report("fan-like rose, Eq. 4.93-4.94 against the commanded feed:", rows)
    _assert_table_4_1_ordering(rows)
    assert rows["fcp(1e-12)"]["max"] < 0.01                            # Table 4.1: 0.0048 %
    assert rows["natural"]["max"] >= 10 * rows["taylor1"]["max"]
    assert 25.0 <= rows["natural"]["max"] <= 50.0                      # Table 4.1: 35 %


@pytest.mark.parametrize("which", ["fitter", "conftest"])
def test_spiral_segments_and_fluctuation(which, spiral_toolpath, displacement):
    """Eq. 4.96 over [0, 4 pi] at eps_S = eps_MSE = 1e-12 (thesis: 16 segments, 273.860 mm)."""
    if which == "fitter":
        from nurbs_cnc.examples import spiral_toolpath as case

        document = case.document()
        curve, table = document.spline().tool_tip, document.arc_length
    else:
        curve, table = spiral_toolpath
    assert table.eps == 1e-12 and abs(table.length - 273.878) < 0.05
    fcp = fit_feed_correction(curve, table, 1e-12)
    s = displacement(table.length, SPIRAL["feed"], SPIRAL["A"], SPIRAL["J"], SPIRAL["Ts"])
    stats = Interpolator(curve, table, "fcp", fcp=fcp).interpolate(s).fluctuation(SPIRAL["Ts"])
    print(f"spiral ({which}, {curve.n_control_points} control points, degree {curve.degree}): "
          f"{fcp.n_segments} segments, max fluctuation {stats.max_percent:.3g} %")
    assert 2 <= fcp.n_segments <= 64
    assert stats.max_percent < 0.01


def test_exact_inverse_against_quadrature(fan_toolpath):
    curve, table = fan_toolpath
    s = np.linspace(0, table.length, 23)
    u = arc_length_inverse(curve, table, s)
    speed = lambda x: float(np.linalg.norm(curve(x, 1)))  # noqa: E731
    knots = curve.breakpoints()
    for si, ui in zip(s[1:-1], u[1:-1]):
        oracle = brentq(lambda x: quad(speed, 0.0, x, points=knots[(knots > 0) & (knots < x)], limit=200,
                                       epsabs=1e-13, epsrel=1e-13)[0] - si, 0.0, 1.0, xtol=1e-15)
        assert abs(ui - oracle) < 1e-11
    assert u[0] == 0.0 and u[-1] == 1.0
