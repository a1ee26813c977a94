"""Eq. 4.32 for G-code A/C words, the plane rotations, and the Taylor-arithmetic oracle itself."""
from __future__ import annotations

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.kinematics import orientation_from_rotary
from nurbs_cnc.core.kinematics.rotations import rotate


def test_orientation_from_rotary_words():
    assert orientation_from_rotary(0.0, 1.234) == pytest.approx([0.0, 0.0, 1.0])
    assert orientation_from_rotary(np.pi / 2, 0.0) == pytest.approx([0.0, 1.0, 0.0])
    assert orientation_from_rotary(-np.pi / 2, np.pi / 2) == pytest.approx([-1.0, 0.0, 0.0])
    O = orientation_from_rotary(0.3, np.array([0.0, 1.0, 2.0]))  # one A word, three C words
    assert O.shape == (3, 3) and np.allclose(np.linalg.norm(O, axis=1), 1.0, rtol=0, atol=1e-15)
    with pytest.raises(InputError, match="rotary position C .*not finite"):
        orientation_from_rotary(0.3, [0.0, np.nan])


def test_rotate_is_the_basic_rotation_matrix():
    rng = np.random.default_rng(2)
    v, angle = rng.normal(size=(50, 3)), rng.uniform(-4, 4, 50)
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    Rx = np.array([[o, z, z], [z, c, -s], [z, s, c]]).transpose(2, 0, 1)
    Rz = np.array([[c, -s, z], [s, c, z], [z, z, o]]).transpose(2, 0, 1)
    assert np.allclose(rotate(v, "x", angle), np.einsum("nij,nj->ni", Rx, v), rtol=0, atol=1e-15)
    assert np.allclose(rotate(v, "z", angle), np.einsum("nij,nj->ni", Rz, v), rtol=0, atol=1e-15)
    assert np.allclose(rotate(rotate(v, "x", angle), "x", -angle), v, rtol=0, atol=1e-15)


def test_taylor_oracle_against_closed_forms(oracle):
    u = np.linspace(0.1, 0.9, 9)
    U = oracle.Jet.variable(u)
    at = oracle.arctan(U * U).derivatives()
    w = 1 + u ** 4
    assert np.allclose(at[1], 2 * u / w, rtol=1e-14)
    assert np.allclose(at[2], (2 - 6 * u ** 4) / w ** 2, rtol=1e-13)
    ac = oracle.arccos(U).derivatives()
    assert np.allclose(ac[3], -(1 + 2 * u ** 2) / (1 - u ** 2) ** 2.5, rtol=1e-14)
    u = np.linspace(0.5, 1.5, 5)  # away from the sqrt branch point
    U = oracle.Jet.variable(u)
    q = (oracle.sin(U) / oracle.sqrt(U)).derivatives()
    f = lambda x: np.sin(x) / np.sqrt(x)  # noqa: E731
    nodes, h = np.arange(-5, 6), 2e-2  # truncation O(h^8) ~ 1e-8 relative at u = 0.5, rounding ~ 1e-9
    fd3 = oracle.fd_weights(nodes, 3) @ f(u + h * nodes[:, None]) / h ** 3
    assert np.allclose(q[3], fd3, rtol=1e-7)
