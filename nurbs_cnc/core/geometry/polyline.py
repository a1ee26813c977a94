"""Exact distance from points to a polyline, vectorized, for polylines whose edges differ in
length by orders of magnitude (a part program: 5 mm lines next to 0.01 mm CAM steps).

Searching only the edges next to the nearest vertex is wrong near a long edge: a point mid-way
along it is far from both its ends, and its nearest vertex may belong to another edge. Here every
edge that can be closer than the nearest-vertex bound is tested: an edge of length L with
midpoint m holds no point closer to x than |x - m| - L / 2, so the candidates of x are the edges
whose midpoint lies within bound + L / 2 of it. Edges are grouped by length (factors of 2), one
k-d tree of midpoints per group, so a ball query never sweeps the short edges with the radius of
a long one.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["polyline_distance"]


def _edge_distance(points: np.ndarray, a: np.ndarray, ab: np.ndarray) -> np.ndarray:
    """Distance of points (N, d) to the edges a + t ab, t in [0, 1] (N, d each, paired)."""
    length2 = np.einsum("ij,ij->i", ab, ab)
    t = np.einsum("ij,ij->i", points - a, ab) / np.where(length2 > 0.0, length2, 1.0)
    foot = a + np.clip(t, 0.0, 1.0)[:, None] * ab
    return np.linalg.norm(points - foot, axis=1)


def polyline_distance(path, points) -> np.ndarray:
    """Distance [path units] of each of ``points`` (N, d) to the polyline ``path`` (M, d).

    Exact for the polyline whatever its edge lengths (module docstring); a path of one distinct
    vertex gives the distance to that vertex. Repeated vertices (a tool at rest) are dropped.
    """
    path = np.asarray(path, dtype=float)
    points = np.asarray(points, dtype=float)
    keep = np.concatenate(([True], np.any(np.diff(path, axis=0) != 0.0, axis=1)))
    p = path[keep]
    if p.shape[0] < 2:
        return np.linalg.norm(points - p[0], axis=1)
    a, ab = p[:-1], np.diff(p, axis=0)
    half = 0.5 * np.linalg.norm(ab, axis=1)
    # Upper bound: the edges around the nearest vertex.
    _, nearest = cKDTree(p).query(points)
    best = np.full(points.shape[0], np.inf)
    for shift in (-1, 0):
        edge = np.clip(nearest + shift, 0, a.shape[0] - 1)
        best = np.minimum(best, _edge_distance(points, a[edge], ab[edge]))
    groups = np.floor(np.log2(np.maximum(half, 1e-300))).astype(int)
    mid = a + 0.5 * ab
    for group in np.unique(groups):
        edges = np.flatnonzero(groups == group)
        reach = half[edges].max()
        hits = cKDTree(mid[edges]).query_ball_point(points, best + reach)
        counts = np.fromiter((len(h) for h in hits), dtype=int, count=len(hits))
        if not counts.any():
            continue
        who = np.repeat(np.arange(points.shape[0]), counts)
        edge = edges[np.concatenate([h for h in hits if h])]
        d = _edge_distance(points[who], a[edge], ab[edge])
        np.minimum.at(best, who, d)
    return best
