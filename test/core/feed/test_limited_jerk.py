"""One transition: closed forms of Eq. 4.79-4.92 against ruckig, numerical integration and the
printed polynomials of Eq. 4.92."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed.limited_jerk import (
    RAMP_FACTOR, Transition, _scalar_length, _scalar_reachable, reachable_feed, transition_duration,
    transition_length, transition_phases,
)
from nurbs_cnc.core.feed.profile import profile_from_pieces

ruckig = pytest.importorskip("ruckig")

A, J = 1000.0, 1.0e4            # spiral tangential limits: A^2/J = 100 mm/s
# (f_s, f_e): full-acceleration (|df| >= A^2/J) and reduced cases, both directions.
CASES = [(0.0, 84.0), (10.0, 100.0), (0.0, 250.0), (20.0, 200.0), (300.0, 20.0), (84.0, 0.0), (80.0, 79.0),
         (150.0, 50.0), (5.0, 5.0 + 1e-3)]


def ruckig_transition(f_s, f_e, A, J):
    """Time-optimal jerk-limited 1-DOF trajectory from (0, f_s, 0) to velocity f_e, acceleration 0."""
    inp = ruckig.InputParameter(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [f_s], [0.0]
    inp.target_velocity, inp.target_acceleration = [f_e], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1e9], [A], [J]
    traj = ruckig.Trajectory(1)
    result = ruckig.Ruckig(1).calculate(inp, traj)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished)
    position, velocity, _ = traj.at_time(traj.duration)
    return traj.duration, position[0], velocity[0]


@pytest.mark.parametrize("f_s,f_e", CASES)
def test_matches_ruckig_time_optimal_trajectory(f_s, f_e):
    duration, length, end_feed = ruckig_transition(f_s, f_e, A, J)
    tr = Transition(f_s, f_e, A, J)
    assert tr.duration == pytest.approx(duration, rel=1e-9, abs=1e-12)
    assert tr.length == pytest.approx(length, rel=1e-9, abs=1e-12)
    profile = profile_from_pieces(tr.pieces(), tr.length, "limited-jerk")
    state = profile.evaluate(profile.duration * (1 - 1e-15), 2)
    assert state[1] == pytest.approx(end_feed, abs=1e-9)
    assert state[2] == pytest.approx(0.0, abs=1e-6)


def test_cases_cover_full_and_reduced_acceleration():
    A_r = np.array([transition_phases(fs, fe, A, J)[0] for fs, fe in CASES])
    assert np.sum(np.isclose(A_r, A)) >= 3 and np.sum(A_r < A * (1 - 1e-9)) >= 3


@pytest.mark.parametrize("shape", ["limited-jerk", "smooth"])
@pytest.mark.parametrize("f_s,f_e", CASES)
def test_length_equals_integrated_profile(shape, f_s, f_e):
    """L_min (Eq. 4.87 / 4.90) equals the integral of the feed over the transition (quad)."""
    tr = Transition(f_s, f_e, A, J, shape)
    pieces = tr.pieces()
    if f_s == f_e:
        assert pieces == [] and tr.length == 0.0
        return
    profile = profile_from_pieces(pieces, tr.length or 1.0, shape)
    edges = profile.breaks
    integral = sum(quad(profile.f, a, b, epsabs=1e-13, epsrel=1e-13)[0] for a, b in zip(edges[:-1], edges[1:]))
    assert transition_length(f_s, f_e, A, J, shape) == pytest.approx(integral, rel=1e-10)
    # Point symmetry of the acceleration phase: L = (f_s + f_e)/2 * T.
    assert tr.length == pytest.approx(0.5 * (f_s + f_e) * tr.duration, rel=1e-12)
    # Bounds hold and are reached.
    t = np.linspace(0, profile.duration, 20001)[:-1]
    _, f, a, j = profile.evaluate(t, 3)
    assert np.abs(a).max() <= A * (1 + 1e-12)
    assert np.abs(j).max() <= J * (1 + 1e-9)
    assert np.abs(j).max() >= 0.999 * J
    assert f.min() >= min(f_s, f_e) - 1e-9 and f.max() <= max(f_s, f_e) + 1e-9


def test_thesis_forms_match_symmetric_identity_vectorized():
    rng = np.random.default_rng(1)
    f_s = rng.uniform(0, 300, 500)
    f_e = rng.uniform(0, 300, 500)
    for shape in ("limited-jerk", "smooth"):
        L = transition_length(f_s, f_e, A, J, shape)
        T = transition_duration(f_s, f_e, A, J, shape)
        np.testing.assert_allclose(L, 0.5 * (f_s + f_e) * T, rtol=1e-11)
        scalar = [_scalar_length(min(a, b), max(a, b), A, J / RAMP_FACTOR[shape]) for a, b in zip(f_s, f_e)]
        np.testing.assert_allclose(L, scalar, rtol=1e-12)


def test_reduced_case_eq_4_87_is_three_halves_power():
    """Eq. 4.87 prints (|J df|)^3 / J^2; dimensionally and by Eq. 4.86 it is ^(3/2)."""
    f, df = 120.0, 50.0               # df < A^2/J: reduced deceleration
    printed = 2 * math.sqrt(J * df) / J * f - (J * df) ** 3 / J**2
    fixed = 2 * math.sqrt(J * df) / J * f - (J * df) ** 1.5 / J**2
    ours = float(transition_length(f, f - df, A, J))
    assert ours == pytest.approx(fixed, rel=1e-14)
    assert abs(printed - ours) > 1.0


@pytest.mark.parametrize("shape", ["limited-jerk", "smooth"])
def test_reachable_feed_inverts_length(shape):
    rng = np.random.default_rng(7)
    f_s = rng.uniform(0, 200, 400)
    L = rng.uniform(1e-3, 80, 400)
    f = reachable_feed(f_s, L, A, J, shape)
    np.testing.assert_allclose(transition_length(f_s, f, A, J, shape), L, rtol=1e-10)
    np.testing.assert_allclose(transition_length(f, f_s, A, J, shape), L, rtol=1e-10)   # time reversal
    scalar = [_scalar_reachable(a, b, A, J / RAMP_FACTOR[shape]) for a, b in zip(f_s, L)]
    np.testing.assert_allclose(f, scalar, rtol=1e-12)


def test_eq_4_92_roots_and_t_a_check():
    """The positive quadratic root / real cubic root solve Eq. 4.92 as printed; T_a picks the branch."""
    for f_s, L in [(0.0, 0.5), (0.0, 60.0), (40.0, 1.0), (40.0, 200.0), (150.0, 3.0)]:
        f = float(reachable_feed(f_s, L, A, J))
        T_a = (f - f_s) / A - A / J                                              # Eq. 4.91
        if T_a >= 0:
            residual = f**2 / (2 * A) + A / (2 * J) * f - (f_s / (2 * A) + A / (2 * J)) * f_s + A * f_s / J - L
            assert abs(residual) <= 1e-9 * max(L, 1.0)
        else:
            x = math.sqrt(J * (f - f_s))
            assert x**3 + 2 * f_s * J * x - L * J**2 == pytest.approx(0.0, abs=1e-9 * L * J**2)
            roots = np.roots([1.0, 0.0, 2 * f_s * J, -L * J**2])
            real = roots[np.abs(roots.imag) < 1e-6 * abs(roots).max()].real
            assert real.size == 1 and real[0] == pytest.approx(x, rel=1e-10)
    # Both branches occur above.
    assert float(reachable_feed(0.0, 0.5, A, J)) < A**2 / J < float(reachable_feed(0.0, 60.0, A, J))


def test_smooth_is_jerk_limited_with_effective_jerk():
    """Cubic ramps with peak jerk J take as long as linear ramps with J / 1.5; jerk is continuous."""
    for f_s, f_e in [(0.0, 250.0), (80.0, 20.0), (10.0, 30.0)]:
        smooth = Transition(f_s, f_e, A, J, "smooth")
        assert smooth.duration == pytest.approx(Transition(f_s, f_e, A, J / 1.5).duration, rel=1e-12)
        assert smooth.duration > ruckig_transition(f_s, f_e, A, J)[0]
        profile = profile_from_pieces(smooth.pieces(), smooth.length, "smooth")
        t = np.linspace(0, profile.duration, 40001)
        jerk = profile.j(t[:-1])
        assert np.abs(np.diff(jerk)).max() <= 6 * 1.5 * J / smooth.phases[1] * (t[1] - t[0]) * 1.01
        assert abs(jerk[0]) < 1e-6 and np.abs(jerk).max() == pytest.approx(J, rel=1e-6)


@pytest.mark.parametrize("kwargs,word", [
    (dict(f_s=-1.0, f_e=10.0, A=A, J=J), "f_s"),
    (dict(f_s=0.0, f_e=10.0, A=0.0, J=J), "A"),
    (dict(f_s=0.0, f_e=10.0, A=A, J=-5.0), "J"),
    (dict(f_s=0.0, f_e=float("nan"), A=A, J=J), "f_e"),
    (dict(f_s=0.0, f_e=10.0, A=A, J=J, shape="trapezoid"), "shape"),
])
def test_bad_transition_input(kwargs, word):
    with pytest.raises(InputError, match=word):
        Transition(**kwargs)
