"""Large inputs: several nodes per pass (100+ control points), spread over the path, and a cap."""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.fitting import fit_toolpath
from nurbs_cnc.core.fitting.tolerance_loop import AUTO_SINGLE_BELOW
from nurbs_cnc.examples import spiral


def test_long_spiral_converges_with_batched_nodes():
    u = np.linspace(0, 2 * np.pi * 60, 3000)   # 60 turns at 50 points per turn
    q = spiral.tool_tip(u)
    result = fit_toolpath(q, degree=5, beta=1e3, alpha=0.0, tol_position=0.02, tol_chord=None)
    r = result.report
    assert result.ok and r.max_error <= 0.02
    assert r.initial_control_points == 151 >= AUTO_SINGLE_BELOW
    batches = [h for h in r.history if len(h.inserted) > 1]
    assert batches, "no pass inserted more than one node"
    # The first batch spreads over the path (the error is everywhere), not over one cluster.
    assert np.ptp(batches[0].inserted) > 0.5
    assert len(set(batches[0].inserted)) == len(batches[0].inserted)
    # Few passes for a large count growth: the point of batching.
    assert len(r.history) < (r.control_points - r.initial_control_points) / 5
    # Dense check of the reported error.
    C = result.tool_tip(np.linspace(0, 1, 400001))
    from scipy.spatial import cKDTree

    assert cKDTree(C).query(q)[0].max() <= 0.02 + 1e-4
