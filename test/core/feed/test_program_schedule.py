"""The feed schedule of a whole program (core.feed.program_schedule) on programs built from exact
lines and arcs: rests at stops, continuity and the jump bound at tangent junctions, programmed feeds,
rapids at the straight-line rapid speed, exact rest-to-rest times against ruckig, and the drive
limits checked independently on the 1 ms axis samples (finite differences, as Eq. 4.93-4.94)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from nurbs_cnc.core.errors import LimitError
from nurbs_cnc.core.feed import AxisLimits, FeedLimits, ScheduleStatus
from nurbs_cnc.core.feed.program_schedule import schedule_program
from nurbs_cnc.core.feed.schedule import MIN_POINTS, path_limits, schedule_toolpath, straight_limits, straight_line
from nurbs_cnc.core.geometry import DoubleSpline, arc_length, arc_length_inverse
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.core.program import Junction, Program

from .programs import arc, line, plate_program, polyline_program, program, segment

ruckig = pytest.importorskip("ruckig")

A, J = 4905.0, 5.0e4                     # the fan feed study's tangential bounds (Sec. 4.7)
LIMITS = FeedLimits(V_max=200.0, A_max=A, J_max=J)


@pytest.fixture(scope="module")
def xy():
    return load_machine("xy_table")


def rest_to_rest(S, v, a=A, j=J) -> float:
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [S], [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    trajectory = ruckig.Trajectory(1)
    ruckig.Ruckig(1).calculate(inp, trajectory)
    return trajectory.duration


def samples(program_, result, machine):
    """Global s, segment index, tool tip and axis positions at t = k Ts, and the feed."""
    Ts = machine.sample_time
    t, s = result.profile.sample(Ts)
    index = result.segment_at(s)
    tips = np.empty((s.size, 3))
    for i, seg in enumerate(program_.segments):
        mask = index == i
        if not mask.any():
            continue
        local = np.clip(s[mask] - result.breaks[i], 0.0, seg.length)
        u = arc_length_inverse(seg.spline.tool_tip, seg.table, local)
        tips[mask] = seg.spline.position(u)
    Q = kinematics_for(machine).inverse(tips, None).Q
    return t, s, index, tips, Q


def fd_usage(Q, Ts, limits) -> np.ndarray:
    """(3, n_axes) max |v|, |a|, |j| of the samples over the limits (velocity, acceleration, jerk)."""
    v = (Q[2:] - Q[:-2]) / (2 * Ts)
    a = (v[2:] - v[:-2]) / (2 * Ts)
    j = (a[2:] - a[:-2]) / (2 * Ts)
    return np.array([np.abs(x).max(axis=0) / np.asarray(lim) for x, lim in zip((v, a, j), limits)])


def test_plate_program(xy):
    """Rapids, sharp corners, a tangent corner arc and a circle at z = 25.8 on the X-Y table."""
    prog = plate_program(z=25.8, feed=50.0)
    limits = FeedLimits(V_max=200.0, A_max=A, J_max=J, chord_error=1e-3, k_star=2.0)
    result = schedule_program(prog, xy, limits)
    assert result.status is ScheduleStatus.OK
    assert result.profile.length == pytest.approx(prog.length, rel=1e-12)
    np.testing.assert_allclose(np.diff(result.breaks), [seg.length for seg in prog.segments], rtol=1e-12)
    # One timeline: segments follow each other, the cycle is their sum.
    starts = np.array([seg.t_start for seg in result.segments])
    ends = np.array([seg.t_end for seg in result.segments])
    np.testing.assert_array_equal(starts[1:], ends[:-1])
    assert starts[0] == 0.0 and ends[-1] == pytest.approx(result.duration, abs=1e-9)
    # Stops rest, the tangent junctions around the corner arc run through.
    assert result.segments[2].max_feed == pytest.approx(50.0)          # the line into the corner arc
    kinds = [j.kind for j in result.junctions]
    assert kinds == ["stop", "stop", "tangent", "tangent", "stop", "stop", "stop", "stop"]
    for j in result.junctions:
        t_j = result.profile.time_at(result.breaks[j.index + 1])
        if j.kind == "stop":
            assert result.profile.f(t_j) <= 1e-4 and j.feed == 0.0
        else:
            assert j.feed > 30.0 and j.feed <= j.bound * (1 + 1e-12)
    t, s, index, tips, Q = samples(prog, result, xy)
    f = result.profile.f(t)
    # Programmed feeds hold in every segment; the tool z is the program's.
    for seg, plan in zip(prog.segments, result.segments):
        inside = index == plan.index
        if seg.motion == "feed":
            assert f[inside].max() <= seg.feed * (1 + 1e-9)
        assert f[inside].max() <= plan.max_feed * (1 + 1e-9) + 1e-9
    np.testing.assert_allclose(tips[:, 2], 25.8, atol=1e-12)
    # Every programmed vertex is visited: the samples pass within one step of each break.
    for b in result.breaks:
        assert np.abs(s - b).min() <= result.profile.f(t).max() * xy.sample_time
    usage = fd_usage(Q, xy.sample_time, [xy.limits("velocity"), xy.limits("acceleration"), xy.limits("jerk")])
    assert usage.max() <= 1.01, usage
    assert result.summary()["segments"][3]["kind"] == "arc"


def test_single_line_is_ruckig_rest_to_rest(xy):
    prog = polyline_program([(20.0, 20.0), (220.0, 120.0)], feed=120.0)
    result = schedule_program(prog, xy, LIMITS)
    assert result.duration == pytest.approx(rest_to_rest(math.hypot(200.0, 100.0), 120.0), rel=1e-9)
    assert result.segments[0].max_feed == pytest.approx(120.0, rel=1e-12)


def test_tangent_collinear_lines_run_as_one_and_stops_add_up(xy):
    """Two collinear lines joined 'tangent' take exactly the time of one line of their length; joined
    'stop', the sum of two rest-to-rest motions."""
    pieces = [segment(line((20, 20, 0), (80, 20, 0)), "line", 150.0, (1,)),
              segment(line((80, 20, 0), (200, 20, 0)), "line", 150.0, (2,))]
    through = schedule_program(Program(tuple(pieces), (Junction("tangent"),)), xy, LIMITS)
    stopped = schedule_program(Program(tuple(pieces), (Junction("stop"),)), xy, LIMITS)
    assert through.duration == pytest.approx(rest_to_rest(180.0, 150.0), rel=1e-9)
    assert stopped.duration == pytest.approx(rest_to_rest(60.0, 150.0) + rest_to_rest(120.0, 150.0), rel=1e-9)
    assert through.junctions[0].feed == pytest.approx(150.0) and stopped.junctions[0].feed == 0.0
    assert math.isinf(through.junctions[0].bound)


def test_feed_change_on_a_tangent_junction(xy):
    """A lower programmed feed after a tangent junction: the first segment decelerates into it."""
    pieces = [segment(line((20, 20, 0), (120, 20, 0)), "line", 180.0, (1,)),
              segment(line((120, 20, 0), (220, 20, 0)), "line", 40.0, (2,))]
    result = schedule_program(Program(tuple(pieces), (Junction("tangent"),)), xy, LIMITS)
    t, s, index, _, _ = samples(Program(tuple(pieces), (Junction("tangent"),)), result, xy)
    f = result.profile.f(t)
    assert f[index == 0].max() == pytest.approx(180.0) and f[index == 1].max() <= 40.0 * (1 + 1e-9)
    assert result.junctions[0].feed == pytest.approx(40.0)


def test_line_to_arc_junction_bound(xy):
    """Tangent line -> arc of radius R: the y drive's acceleration jumps by f^2 / R; spread over one
    Ts it keeps the jerk limit for f <= sqrt(j_y Ts R) (44.7 mm/s at R = 20), which binds at both
    junctions (the arc itself allows more)."""
    R = 20.0
    pieces = [segment(line((20, 50, 0), (120, 50, 0)), "line", 150.0, (1,)),
              segment(arc((120, 50 + R), R, -math.pi / 2, 0.0), "arc", 150.0, (2,)),
              segment(line((120 + R, 50 + R, 0), (120 + R, 200, 0)), "line", 150.0, (3,))]
    prog = program(pieces)
    assert [j.kind for j in prog.junctions] == ["tangent", "tangent"]
    result = schedule_program(prog, xy, LIMITS)
    bound = math.sqrt(xy.axis("y").jerk * xy.sample_time * R)
    assert result.junctions[0].bound == pytest.approx(bound, rel=1e-9)
    assert result.junctions[0].feed == pytest.approx(bound, rel=1e-9)
    assert result.junctions[1].feed == pytest.approx(bound, rel=1e-9)
    assert bound < result.segments[1].max_feed <= 150.0 * (1 + 1e-12)         # inside the arc it is faster
    # The lines reach their own feed: the junction's limit holds only a few periods around it.
    assert result.segments[0].max_feed == pytest.approx(150.0) and result.segments[2].max_feed == pytest.approx(150.0)
    _, _, _, _, Q = samples(prog, result, xy)
    usage = fd_usage(Q, xy.sample_time, [xy.limits("velocity"), xy.limits("acceleration"), xy.limits("jerk")])
    assert usage.max() <= 1.01, usage


def test_rapid_runs_the_straight_line_at_the_rapid_speeds(xy):
    """A G0 along (3, 4) / 5: the largest feed both axes follow is min(v_x / 0.6, v_y / 0.8)."""
    pieces = [segment(line((20, 20, 0), (140, 180, 0)), "rapid", lines=(1,)),
              segment(line((140, 180, 0), (160, 180, 0)), "line", 30.0, (2,))]
    prog = program(pieces)
    result = schedule_program(prog, xy, LIMITS)
    expected = min(xy.axis("x").rapid / 0.6, xy.axis("y").rapid / 0.8)
    assert result.segments[0].feed_cap == pytest.approx(expected, rel=1e-12)
    assert result.segments[0].max_feed == pytest.approx(expected, rel=1e-9)        # V_max = 200 does not cap it
    assert result.junctions[0].kind == "stop" and result.junctions[0].reason
    _, _, index, _, Q = samples(prog, result, xy)
    v = np.abs(Q[2:] - Q[:-2]) / (2 * xy.sample_time)
    assert v[index[1:-1] == 0, 1].max() <= xy.axis("y").rapid * 1.001


def test_programmed_feed_above_vmax_is_capped(xy):
    result = schedule_program(polyline_program([(20.0, 20.0), (250.0, 20.0)], feed=500.0), xy, LIMITS)
    assert result.segments[0].feed_cap == LIMITS.V_max
    assert result.segments[0].max_feed == pytest.approx(LIMITS.V_max)


def test_zero_length_segment_takes_no_time(xy):
    a = segment(line((20, 20, 0), (100, 20, 0)), "line", 100.0, (1,))
    dot = segment(line((100, 20, 0), (100, 20, 0)), "line", 100.0, (2,))
    b = segment(line((100, 20, 0), (100, 120, 0)), "line", 100.0, (3,))
    with_dot = schedule_program(Program((a, dot, b), (Junction("tangent"), Junction("stop"))), xy, LIMITS)
    without = schedule_program(Program((a, b), (Junction("stop"),)), xy, LIMITS)
    assert with_dot.duration == pytest.approx(without.duration, rel=1e-12)
    assert with_dot.segments[1].duration == 0.0
    assert [j.kind for j in with_dot.junctions] == ["stop", "stop"]


def test_errors_name_the_segment(xy):
    prog = polyline_program([(20.0, 20.0), (100.0, 20.0), (350.0, 20.0)], feed=100.0)     # x stroke is 0..300
    with pytest.raises(LimitError, match=r"segment 1 \(line 2\), a 250 mm line from s = 80 mm"):
        schedule_program(prog, xy, LIMITS)


def test_one_segment_program_is_schedule_toolpath(xy):
    from nurbs_cnc.examples import build

    document = build("extreme_knot")
    spline, table = document.spline(), document.arc_length
    prog = Program.single(spline, table)
    limits = FeedLimits(V_max=200.0, A_max=A, J_max=J, chord_error=1e-3, k_star=2.0)
    ours = schedule_program(prog, xy, limits, min_points=MIN_POINTS)
    single = schedule_toolpath(document.spline(), document.arc_length, xy, limits)
    assert ours.duration == pytest.approx(single.duration, rel=1e-12)
    np.testing.assert_array_equal(ours.curve.s, single.curve.s)


def test_straight_lines_in_one_pass_equal_their_own_curves():
    """The vectorized pass over straight lines against each line's own constraint curve, on the A/C
    machine with a tilted, constant tool axis (its A and C are fixed, so its limits are constant)."""
    machine = load_machine("five_axis_trt")
    kin, axes = kinematics_for(machine), AxisLimits.from_machine(machine)
    limits = FeedLimits(V_max=200.0, A_max=1000.0, J_max=1.0e4, chord_error=1e-3, k_star=2.0)
    tilt = np.array([np.sin(0.3) * np.cos(0.7), np.sin(0.3) * np.sin(0.7), np.cos(0.3)])
    splines = []
    for p0, p1 in (((0, 0, 0), (40, 10, -5)), ((40, 10, -5), (-20, 60, 15))):
        p0, p1 = np.array(p0, float), np.array(p1, float)
        tip = line(p0, p1)
        splines.append(DoubleSpline(tip, line(p0 + 10.0 * tilt, p1 + 10.0 * tilt)))
    tables = [arc_length(s.tool_tip, 1e-12) for s in splines]
    lines = [straight_line(s) for s in splines]
    assert all(x is not None for x in lines)
    batch = straight_limits(lines, [t.length for t in tables], np.full(2, 150.0), kin, axes, limits)
    for spline, table, fast in zip(splines, tables, batch):
        own = path_limits(spline, table, kin, axes, FeedLimits(150.0, 1000.0, 1.0e4, chord_error=1e-3, k_star=2.0),
                          min_points=5)
        np.testing.assert_allclose(own.curve.feed, fast.curve.feed[0], rtol=1e-9)
        np.testing.assert_allclose(own.curve.ladder, np.repeat(fast.curve.ladder[:, :1], own.curve.s.size, axis=1),
                                   rtol=1e-9)
        np.testing.assert_allclose(fast.start[0], own.start[0], rtol=1e-9, atol=1e-12)
    # An arc is not straight; neither is a line whose tool axis turns.
    assert straight_line(DoubleSpline(arc((0, 0), 5.0, 0.0, 1.0))) is None
    turning = DoubleSpline(line((0, 0, 0), (10, 0, 0)), line((0, 0, 10), (10, 3, 10)))
    assert straight_line(turning) is None


def test_many_stopped_lines_match_their_sum(xy):
    """A zig-zag of 200 short lines with a stop at each corner: the cycle is the sum of the lines'
    rest-to-rest times (each at its programmed feed)."""
    rng = np.random.default_rng(3)
    angle = np.cumsum(rng.choice([-1.0, 1.0], 201))
    points = 150.0 + np.cumsum(np.column_stack([np.cos(angle), np.sin(angle)]) * 0.7, axis=0)
    prog = polyline_program([tuple(p) for p in points], feed=80.0)
    result = schedule_program(prog, xy, LIMITS)
    expected = sum(rest_to_rest(seg.length, 80.0) for seg in prog.segments)
    assert result.duration == pytest.approx(expected, rel=1e-9)
    assert all(j.kind == "stop" for j in result.junctions)


def test_machine_rapid_speeds():
    from nurbs_cnc.core.errors import InputError
    from nurbs_cnc.core.machine import machine_from_mapping

    assert load_machine("five_axis_trt").limits("rapid") == (250.0, 250.0, 250.0, 2.897, 5.061)
    axes = {n: {"unit": "mm", "stroke": [0, 100], "velocity": 50, "acceleration": 1e3, "jerk": 1e4} for n in "xy"}
    assert machine_from_mapping({"kinematics": "xy_table", "axes": axes}).limits("rapid") == (50.0, 50.0)
    axes["y"] = {**axes["y"], "rapid": 80}
    with pytest.raises(InputError, match=r"axes.y.rapid = 80 mm/s exceeds the axis' velocity limit 50 mm/s"):
        machine_from_mapping({"kinematics": "xy_table", "axes": axes}, source="m.yaml")


def test_pipeline_schedules_a_program_with_the_run_settings(xy):
    from nurbs_cnc.pipeline import RunConfig
    from nurbs_cnc.pipeline.program import schedule_program_feed

    config = RunConfig(machine="xy_table", v_max=200.0, a_max=A, j_max=J, chord_error=1e-3, k_star=2.0)
    ours = schedule_program_feed(plate_program(), "xy_table", config)
    direct = schedule_program(plate_program(), xy, FeedLimits(200.0, A, J, chord_error=1e-3, k_star=2.0,
                                                               Ts=xy.sample_time))
    assert ours.duration == direct.duration


def random_program(rng: np.random.Generator):
    """Lines and tangent arcs of random lengths, radii and feeds, sharp turns between some, a
    rapid now and then, kept on the X-Y table: junction kinds from the geometry."""
    position, heading = np.array([150.0, 150.0]), rng.uniform(0.0, 2 * math.pi)
    pieces = []
    for k in range(int(rng.integers(3, 14))):
        if np.linalg.norm(position - 150.0) > 90.0:        # a corner that turns back inside
            heading = math.atan2(150.0 - position[1], 150.0 - position[0])
        if rng.random() < 0.45:
            length = float(10.0 ** rng.uniform(-2, 1.5))
            end = position + length * np.array([math.cos(heading), math.sin(heading)])
            kind = "rapid" if rng.random() < 0.15 else "line"
            pieces.append(segment(line((*position, 0.0), (*end, 0.0)), kind, None if kind == "rapid" else
                                  float(rng.uniform(5.0, 300.0)), (k + 1,)))
            position = end
        else:
            radius = float(10.0 ** rng.uniform(-0.5, 1.5))
            sweep = float(rng.uniform(0.05, 1.5 * math.pi)) * (1 if rng.random() < 0.5 else -1)
            side = 1.0 if sweep > 0 else -1.0
            centre = position + side * radius * np.array([-math.sin(heading), math.cos(heading)])
            a0 = math.atan2(position[1] - centre[1], position[0] - centre[0])
            pieces.append(segment(arc(tuple(centre), radius, a0, a0 + sweep), "arc", float(rng.uniform(5.0, 300.0)),
                                  (k + 1,)))
            position = np.asarray(pieces[-1].end_points()[1][:2])
            heading += sweep
        if rng.random() < 0.3:
            heading += rng.uniform(-2.5, 2.5)               # a sharp corner
    return program(pieces, tangent_deg=1e-4)


@pytest.mark.parametrize("seed", range(int(__import__("os").environ.get("PROGRAM_FUZZ_SEEDS", 12))))
def test_random_programs_never_raise_and_keep_the_limits(xy, seed):
    rng = np.random.default_rng(seed)
    prog = random_program(rng)
    limits = FeedLimits(V_max=float(rng.uniform(20.0, 300.0)), A_max=float(rng.uniform(200.0, 4905.0)),
                        J_max=float(rng.uniform(5e3, 1e5)), chord_error=1e-3, k_star=2.0)
    result = schedule_program(prog, xy, limits)
    t, s, index, _, Q = samples(prog, result, xy)
    f = result.profile.f(t)
    for seg, plan in zip(prog.segments, result.segments):       # rapids are not capped by V_max
        inside = index == plan.index
        assert not inside.any() or f[inside].max() <= plan.feed_cap * (1 + 1e-9) + 1e-9
        assert seg.motion == "rapid" or plan.feed_cap <= limits.V_max
    for j in result.junctions:
        if j.kind == "stop":
            assert result.profile.f(result.profile.time_at(result.breaks[j.index + 1])) <= 1e-4      # time_at is within ~1e-6 s
    usage = fd_usage(Q, xy.sample_time, [xy.limits("velocity"), xy.limits("acceleration"), xy.limits("jerk")])
    assert usage.max() <= 1.01, usage
