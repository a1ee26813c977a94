"""Shared data for the fitting tests: small analytic CL paths."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))  # independent.py, the scipy-only check of a fit


def helix_points(n: int = 60, turns: float = 1.0):
    u = np.linspace(0.0, 2 * np.pi * turns, n)
    return np.column_stack([20 * np.cos(u), 20 * np.sin(u), 5 * u])


@pytest.fixture
def rng():
    return np.random.default_rng(20111102)


@pytest.fixture
def helix():
    return helix_points
