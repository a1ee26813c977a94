"""One reference stream over a whole program (core objects only): a square corner of two exact
lines into a quarter circle, scheduled on the X-Y table and interpolated sample by sample. The
reference is checked against the analytic line and circle (not our NURBS), stops on the corner,
and every sample knows its segment and source line."""
from __future__ import annotations

import math

import numpy as np
import pytest

from nurbs_cnc.core.errors import DomainError, InputError
from nurbs_cnc.core.feed import FeedLimits
from nurbs_cnc.core.feed.program_schedule import schedule_program
from nurbs_cnc.core.interpolation import STOP_SNAP, ProgramInterpolator, fit_feed_correction
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.core.program import Junction, Program, Segment
from nurbs_cnc.core.program.curves import arc_spline, line_spline, segment_table

A, B, C = np.array([10.0, 10.0, 5.0]), np.array([60.0, 10.0, 5.0]), np.array([60.0, 40.0, 5.0])
CENTRE, R = np.array([40.0, 40.0, 5.0]), 20.0          # quarter circle from C to (40, 60, 5)
D = np.array([40.0, 60.0, 5.0])


def segment(spline, lines, kind, fcp=True):
    table = segment_table(spline, 1e-10)
    return Segment(spline, table, kind=kind, feed=80.0, source_lines=lines,
                   fcp=fit_feed_correction(spline.tool_tip, table, 1e-12) if fcp else None)


@pytest.fixture(scope="module")
def run():
    program = Program((segment(line_spline(A, B), (3,), "line"), segment(line_spline(B, C), (4,), "line"),
                       segment(arc_spline(CENTRE, [0, 0, 1], C, D, math.pi / 2), (5,), "arc", fcp=False)),
                      (Junction("stop", math.pi / 2, "corner"), Junction("tangent", 0.0)))
    machine = load_machine("xy_table")
    schedule = schedule_program(program, machine, FeedLimits(80.0, 2000.0, 2.0e4))
    t, s = schedule.profile.sample(machine.sample_time)
    return program, schedule, ProgramInterpolator.from_schedule(program, schedule).interpolate(s), t


def test_every_sample_lies_on_the_programmed_line_or_circle(run):
    _, schedule, result, _ = run
    P = result.position
    on_ab = result.segment == 0
    on_bc = result.segment == 1
    on_arc = result.segment == 2
    assert on_ab.sum() > 100 and on_bc.sum() > 100 and on_arc.sum() > 100
    np.testing.assert_allclose(P[on_ab][:, 1:], np.tile(A[1:], (on_ab.sum(), 1)), atol=1e-12)
    np.testing.assert_allclose(P[on_bc][:, [0, 2]], np.tile(B[[0, 2]], (on_bc.sum(), 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(P[on_arc] - CENTRE, axis=1), R, atol=1e-9)
    # The arc's local displacement is its arc length from C: the angle travelled is s / R.
    angle = np.arctan2(P[on_arc, 1] - CENTRE[1], P[on_arc, 0] - CENTRE[0])
    np.testing.assert_allclose(angle, result.local_s[on_arc] / R, atol=1e-7)
    np.testing.assert_allclose(P[[0, -1]], [A, D], atol=1e-12)
    assert result.status == "ok"


def test_the_corner_is_visited_at_rest_and_segments_carry_their_source_lines(run):
    _, schedule, result, t = run
    at_corner = np.flatnonzero(np.all(result.position == B, axis=1))
    assert at_corner.size >= 1
    k = at_corner[0]
    assert schedule.profile.f(t[k]) < 1e-2                       # mm/s: the feed rests there
    assert abs(t[k] - schedule.segments[0].t_end) <= 1e-3
    assert set(result.source_line.tolist()) == {3, 4, 5}
    np.testing.assert_array_equal(result.source_line, np.array([3, 4, 5])[result.segment])
    assert np.all(np.diff(result.s) >= 0.0) and np.all(np.diff(result.segment) >= 0)


def test_snapping_only_touches_samples_next_to_a_stop(run):
    program, schedule, result, t = run
    raw = schedule.profile.s(t)
    moved = np.flatnonzero(result.s != np.clip(raw, 0.0, schedule.breaks[-1]))
    assert np.all(np.abs(result.s[moved] - raw[moved]) <= STOP_SNAP)
    assert np.all(np.isin(result.s[moved], [0.0, schedule.breaks[1], schedule.breaks[-1]]))


def test_bad_displacements_and_breaks_are_refused(run):
    program, schedule, _, _ = run
    interpolator = ProgramInterpolator.from_schedule(program, schedule)
    with pytest.raises(DomainError, match="must lie in"):
        interpolator.interpolate([0.0, schedule.breaks[-1] + 1.0])
    with pytest.raises(InputError, match="not finite"):
        interpolator.interpolate([0.0, math.nan])
    with pytest.raises(InputError, match="breaks"):
        ProgramInterpolator(program, [0.0, 1.0])
