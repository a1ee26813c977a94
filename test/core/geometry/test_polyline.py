"""Exact point-to-polyline distance: the nearest vertex can belong to another edge than the
nearest point (a point mid-way along a long edge), checked against a brute force over all edges
and against a hand-made case the nearest-vertex search got wrong."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.control import path_distance
from nurbs_cnc.core.geometry.polyline import polyline_distance
from nurbs_cnc.pipeline.metrics import polyline_distance as metrics_distance

# A 100 mm edge along x, a 2 mm step up, a 50 mm edge back: (50, 0.9) is 0.9 mm above the first
# edge, and its nearest vertex (50, 2), 1.1 mm away, ends the last edge.
LONG_EDGE = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 2.0], [50.0, 2.0]])
MIDWAY = np.array([[50.0, 0.9], [25.0, -0.3]])


def brute_force(path, points):
    a, b = path[:-1], path[1:]
    ab = b - a
    t = np.clip(np.einsum("pkd,kd->pk", points[:, None] - a, ab) / np.einsum("kd,kd->k", ab, ab), 0, 1)
    foot = a + t[..., None] * ab
    return np.linalg.norm(points[:, None] - foot, axis=2).min(axis=1)


@pytest.mark.parametrize("distance", [polyline_distance, metrics_distance, path_distance])
def test_a_point_midway_along_a_long_edge_is_measured_to_that_edge(distance):
    np.testing.assert_allclose(distance(LONG_EDGE, MIDWAY), [0.9, 0.3], rtol=0, atol=1e-12)


def test_edges_of_very_different_lengths_match_the_brute_force():
    rng = np.random.default_rng(7)
    steps = rng.normal(size=(400, 3)) * np.where(rng.random(400) < 0.1, 40.0, 0.05)[:, None]
    path = np.cumsum(steps, axis=0)
    points = path[rng.integers(0, 400, 300)] + rng.normal(size=(300, 3)) * 3.0
    np.testing.assert_allclose(polyline_distance(path, points), brute_force(path, points), rtol=0, atol=1e-9)


def test_repeated_vertices_and_a_single_point():
    path = np.array([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [10.0, 0.0]])
    np.testing.assert_allclose(polyline_distance(path, [[5.0, 1.0], [12.0, 0.0]]), [1.0, 2.0])
    np.testing.assert_allclose(polyline_distance(np.zeros((3, 2)), [[3.0, 4.0]]), [5.0])
