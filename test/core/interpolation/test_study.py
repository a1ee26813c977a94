"""The feed-fluctuation study of Sec. 4.7 (Table 4.1, Fig. 4.14) and the spiral's segments.

Set-up of Table 4.1: constant 50 mm/s, A = 4905 mm/s^2, J = 5e4 mm/s^3, Ts = 1 ms, limited-jerk
rest-to-rest profile (the feed engineer's planner), eps_S = 1e-12; Eq. 4.93-4.94 against the
commanded feed, as the thesis measures.

Three fans:

* the fitter's fan (``nurbs_cnc.examples.fan_toolpath``, the project's stand-in for the thesis' 89
  points: quintic, 55 control points, turns of 0.3 1/mm). Eq. 4.93's own error on it (the exact
  arc-length interpolation against the commanded feed) is 0.0045 %, so it measures the interpolators.
  The Taylor methods come out as in the thesis (taylor1 mean 0.048 % vs 0.049 %, taylor2 max 0.0028
  % vs 0.00285 %, both at the turns); natural interpolation fluctuates twice as much (65 / 23 % vs
  35 / 10 %), and the feed correction polynomial is ~15x worse at each eps_MSE (fcp(1e-8) mean
  0.40 % vs 0.025 %, fcp(1e-12) max 0.081 % vs 0.0048 %). Both measure how far u(s) is from
  linear: the fitter's parameter correction leaves |C'(u)| between 0.35 and 1.58 times S, with a
  dip ~10 mm long at every turn (chord-length parameters on the same knots give 0.87-1.18), and
  a 7th-order segment that meets the MSE of Eq. 4.17 on average still misses the slope of u(s)
  across such a dip. So two of the thesis' orderings do not hold here: taylor1 > fcp(1e-8) (the
  1e-8 polynomial is 8x worse in mean) and fcp(1e-12) ~ taylor2 (24x in mean); asserted instead:
  the fcp rows fall with eps_MSE and reach the thesis' fcp(1e-12) level (max < 0.01 %) at
  eps_MSE = 1e-15. The Taylor rows' maxima leave out the step that closes a Taylor run's end gap
  (the interpolator lands the last sample on u_m: taylor2 jumps by 0.33 % there; the thesis' runs
  do not close it).
* the fan-like rose of conftest.py has gentle turns (0.08 1/mm) and a smooth parameterization;
  there every ordering of Table 4.1 holds but taylor1 > fcp(1e-8) (fcp(1e-8) is 20x worse).
* the rose with sharpened tips (conftest.build_sharpened_rose, c = 0.08 and 0.1: 590 mm, tips of
  0.10 1/mm, natural 33.5 / 13.6 % like the thesis' 35 / 10 %): every ordering of Table 4.1 holds,
  taylor1 > fcp(1e-8) in mean by 1.5x / 1.4x (thesis 1.9x; in max the thesis' own column has
  taylor1 < fcp(1e-8), 0.24 < 0.358, and so does this rose), fcp(1e-8) = fcp(1e-10) (thesis
  0.0253 / 0.0120 %), fcp(1e-12) mean 0.00083 % at c = 0.1 (thesis 0.00081 %), max below 0.01 %.

Why taylor1 > fcp(1e-8) holds on one path and not another: halving a segment cuts its MSE by two
to three decades, so the MSE the bisection of Eq. 4.17 stops at falls anywhere below eps_MSE and
fcp(eps) moves in steps. On the plain rose the 8-segment fit reaches MSE = 0.28 eps at 1e-8 and
stops (mean 0.45 %); below eps = 2.8e-9 it takes 16 segments and the mean drops 29x to 0.016 %,
under taylor1's 0.023 %. Sharpening the tips by c >= 0.06 pushes the 8-segment MSE above 1e-8, so
1e-8 already gets the 16 segments; taylor1 > fcp(1e-8) then holds for c from 0.08 to 0.12 (at 0.06
the means tie, 0.019 %), and from c = 0.14 the 16 segments are coarse for the sharper tips and the
order flips back (scanned at c = 0 to 0.3). The thesis' fcp(1e-8) ~ fcp(1e-10) rows show the
same step.

Orderings asserted on all three: natural >> taylor1; taylor2 << taylor1; fcp(1e-8) >= fcp(1e-10) >>
fcp(1e-12); taylor-knots ~ taylor2; besides, fcp(1e-12) ~ taylor2 on the roses, and the whole of
Table 4.1's ordering with fcp(1e-12) below 0.01 % on the sharpened one.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from nurbs_cnc.core.interpolation import (Interpolator, InterpolationStatus, arc_length_inverse, feed_fluctuation,
                                          fit_feed_correction)

FAN = dict(feed=50.0, A=4905.0, J=5.0e4, Ts=1e-3)       # Sec. 4.7, seed fan_toolpath.interpolation_study
SPIRAL = dict(feed=84.0, A=1000.0, J=1.0e4, Ts=1e-3)    # Sec. 4.7: tangential limits, peak feed of Fig. 4.21
CASES = (("natural", None), ("taylor1", None), ("taylor2", None), ("taylor-knots", None),
         ("fcp", 1e-8), ("fcp", 1e-10), ("fcp", 1e-12))
THESIS = {"taylor1": (0.24, 0.049), "taylor2": (0.00285, 0.000158), "fcp(1e-12)": (0.0048, 0.00081)}  # Table 4.1


def _study(spline, table, s, feed, cases=CASES):
    rows = {}
    for method, eps in cases:
        result = Interpolator(spline, table, method, eps_mse=eps).interpolate(s)
        stats = result.fluctuation(FAN["Ts"], feed)
        percent = np.abs(stats.percent)
        # The interpolator closes a Taylor run's end gap in its last step (the last central difference).
        path = percent[:-1] if result.status is InterpolationStatus.END_CORRECTED else percent
        key = method if eps is None else f"fcp({eps:g})"
        rows[key] = dict(max=stats.max_percent, mean=stats.mean_percent, path_max=float(path.max()),
                         segments=result.details.get("segments"), status=result.status.value)
    return rows


def _report(title, rows, floor=None):
    lines = [title] + [f"  {k:<13} max {v['max']:.4g} % (path {v['path_max']:.4g} %)  mean {v['mean']:.4g} %"
                       + (f"  ({v['segments']} segments)" if v["segments"] else "") for k, v in rows.items()]
    if floor is not None:
        lines.append(f"  exact interpolation under Eq. 4.93 vs the commanded feed: max {floor:.4g} %")
    print("\n".join(lines))


def _assert_common_ordering(rows):
    mean = {k: v["mean"] for k, v in rows.items()}
    peak = {k: v["path_max"] for k, v in rows.items()}
    assert mean["natural"] >= 10 * mean["taylor1"] and peak["natural"] >= 10 * peak["taylor1"]   # natural >> taylor1
    assert mean["taylor2"] * 5 <= mean["taylor1"] and peak["taylor2"] * 5 <= peak["taylor1"]     # 2nd >> 1st order
    assert mean["fcp(1e-08)"] >= mean["fcp(1e-10)"] >= 3 * mean["fcp(1e-12)"]
    assert peak["fcp(1e-08)"] >= peak["fcp(1e-10)"] >= 3 * peak["fcp(1e-12)"]
    assert 0.5 <= mean["taylor-knots"] / mean["taylor2"] <= 2.0
    segments = [rows[f"fcp({e:g})"]["segments"] for e in (1e-8, 1e-10, 1e-12)]
    assert segments == sorted(segments) and segments[0] < segments[-1]


@pytest.fixture(scope="module")
def fitters_fan():
    from nurbs_cnc.examples import fan_toolpath

    document = fan_toolpath.document()
    return document.spline(), document.arc_length


@pytest.fixture(scope="module")
def fitters_fan_study(fitters_fan, displacement):
    spline, table = fitters_fan
    s = displacement(table.length, FAN["feed"], FAN["A"], FAN["J"], FAN["Ts"])
    exact = Interpolator(spline, table, "natural").exact_positions(s)
    floor = feed_fluctuation(exact, s, FAN["Ts"], FAN["feed"]).max_percent
    return _study(spline, table, s, FAN["feed"]), floor, s


@pytest.fixture(scope="module")
def gentle_fan_study(fan_toolpath, fan_displacement):
    curve, table = fan_toolpath
    return _study(curve, table, fan_displacement, FAN["feed"])


def test_table_4_1_on_the_fitters_fan(fitters_fan_study, fitters_fan):
    rows, floor, s = fitters_fan_study
    _report("fitter's fan, Eq. 4.93-4.94 against the commanded feed:", rows, floor)
    _assert_common_ordering(rows)
    # Eq. 4.93 itself: the exact motion through turns of 0.3 1/mm deviates by less than 0.01 %.
    assert floor < 0.01
    assert rows["natural"]["max"] >= 10 * rows["taylor1"]["max"]                # natural >= 10x taylor1
    # The Taylor rows at the thesis' level (Table 4.1).
    assert 0.5 <= rows["taylor1"]["mean"] / THESIS["taylor1"][1] <= 2.0
    assert rows["taylor1"]["path_max"] <= 2.5 * THESIS["taylor1"][0]
    assert rows["taylor2"]["path_max"] < 0.01 and rows["taylor2"]["mean"] <= 2.5 * THESIS["taylor2"][1]
    # The feed correction polynomial (module docstring): fcp(1e-8) >= fcp(1e-10) >> fcp(1e-12) above,
    # and eps_MSE = 1e-15 reaches the thesis' fcp(1e-12) level.
    spline, table = fitters_fan
    tight = _study(spline, table, s, FAN["feed"], cases=(("fcp", 1e-15),))["fcp(1e-15)"]
    print(f"  fcp(1e-15)    max {tight['max']:.4g} %  mean {tight['mean']:.4g} %  ({tight['segments']} segments)")
    assert tight["max"] < 0.01 and 5 * tight["mean"] <= rows["fcp(1e-12)"]["mean"]
    assert tight["segments"] > rows["fcp(1e-12)"]["segments"]


def test_table_4_1_on_a_gentle_fan(gentle_fan_study):
    rows = gentle_fan_study
    _report("fan-like rose, Eq. 4.93-4.94 against the commanded feed:", rows)
    _assert_common_ordering(rows)
    assert 0.2 <= rows["fcp(1e-12)"]["mean"] / rows["taylor2"]["mean"] <= 5.0  # fcp(1e-12) ~ taylor2
    assert rows["fcp(1e-12)"]["max"] < 0.01                                     # Table 4.1: 0.0048 %
    assert rows["natural"]["max"] >= 10 * rows["taylor1"]["max"]
    assert 25.0 <= rows["natural"]["max"] <= 50.0                               # Table 4.1: 35 %


@pytest.mark.parametrize("c", [0.08, 0.1])
def test_table_4_1_ordering_on_a_rose_with_sharpened_tips(c, sharpened_rose, displacement):
    curve, table = sharpened_rose(c)
    rows = _study(curve, table, displacement(table.length, FAN["feed"], FAN["A"], FAN["J"], FAN["Ts"]), FAN["feed"])
    _report(f"rose with sharpened tips (c = {c}), {table.length:.1f} mm:", rows)
    mean = {k: v["mean"] for k, v in rows.items()}
    peak = {k: v["path_max"] for k, v in rows.items()}
    _assert_common_ordering(rows)
    assert rows["natural"]["max"] >= 10 * rows["taylor1"]["max"]                # natural >> taylor1
    assert mean["taylor1"] > mean["fcp(1e-08)"]                                 # Table 4.1's mean column
    assert mean["fcp(1e-08)"] >= mean["fcp(1e-10)"] >= 5 * mean["fcp(1e-12)"]  # >= then >>
    assert rows["fcp(1e-12)"]["max"] < 0.01                                     # Table 4.1: 0.0048 %
    # fcp(1e-12) ~ taylor2: both well below every other row (their means are 11-28x apart; thesis 5x)
    fine = max(mean["fcp(1e-12)"], mean["taylor2"])
    assert all(fine * 5 <= mean[k] for k in ("natural", "taylor1", "fcp(1e-08)", "fcp(1e-10)"))
    assert max(peak["fcp(1e-12)"], peak["taylor2"]) * 5 <= min(peak["taylor1"], peak["fcp(1e-10)"])
    assert 25.0 <= rows["natural"]["max"] <= 50.0                               # Table 4.1: 35 %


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
