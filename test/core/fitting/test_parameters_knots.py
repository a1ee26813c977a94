"""Chord-length parameters (Eq. 3.31-3.32), the averaged knot vector (Eq. 3.33-3.35), start count."""
from __future__ import annotations

import numpy as np
import pytest
from geomdl import fitting as gfit

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.fitting.knot_vector import averaged_knot_vector, initial_control_point_count
from nurbs_cnc.core.fitting.parameters import chord_length_parameters, zero_chords


def test_chord_length_parameters_match_geomdl(rng):
    q = np.cumsum(rng.uniform(-3, 3, (40, 3)), axis=0)
    u = chord_length_parameters(q)
    np.testing.assert_allclose(u, gfit.compute_params_curve(q.tolist()), atol=1e-14)
    assert u[0] == 0.0 and u[-1] == 1.0
    # Eq. 3.32: parameter steps proportional to the chords.
    np.testing.assert_allclose(np.diff(u) * np.linalg.norm(np.diff(q, axis=0), axis=1).sum(),
                               np.linalg.norm(np.diff(q, axis=0), axis=1), rtol=1e-12)


def test_zero_chord_is_named():
    q = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    assert zero_chords(q).tolist() == [2]
    with pytest.raises(InputError, match="points 1 and 2 coincide"):
        chord_length_parameters(q)


@pytest.mark.parametrize("p,n_control", [(3, 16), (3, 4), (5, 30), (2, 50), (3, 120)])
def test_averaged_knots_match_geomdl_and_hold_data_in_every_span(rng, p, n_control):
    q = np.cumsum(rng.uniform(0.1, 3, (120, 3)), axis=0)
    u = chord_length_parameters(q)
    U = averaged_knot_vector(u, n_control, p)
    ref = gfit.compute_knot_vector2(p, u.size, n_control, u.tolist())
    np.testing.assert_allclose(U, ref, atol=1e-15)
    assert U.size == n_control + p + 1
    # Every non-empty knot span holds at least one parameter (the thesis' non-singularity argument).
    breaks = np.unique(U)
    counts = np.histogram(u, bins=breaks)[0]
    assert counts.min() >= 1


def test_averaged_knots_reject_impossible_counts():
    u = np.linspace(0, 1, 10)
    with pytest.raises(InputError, match="p \\+ 1 = 4 <= n \\+ 1 <= M \\+ 1 = 10"):
        averaged_knot_vector(u, 11, 3)
    with pytest.raises(InputError, match="p \\+ 1 = 4"):
        averaged_knot_vector(u, 3, 3)


def test_initial_count_is_the_thesis_five_percent():
    # Sec. 3.4.4: 300 points -> 16 control points, 613 points -> 31.
    assert initial_control_point_count(300) == 16
    assert initial_control_point_count(613) == 31
