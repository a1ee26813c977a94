"""Chord-length parameters of the data points (thesis Eq. 3.31-3.32) and zero-chord handling.

The data are the M + 1 tool-tip CC points ``q^t_k`` (mm). Their parameters ``u_bar`` start as the
normalized cumulative chord length and are later corrected by point projection
(:mod:`.parameter_correction`).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import InputError

__all__ = ["chord_lengths", "chord_length_parameters", "zero_chords"]


def chord_lengths(q: np.ndarray) -> np.ndarray:
    """``|q_k - q_{k-1}|`` for k = 1..M (the terms of Eq. 3.31), shape (M,), mm."""
    return np.linalg.norm(np.diff(q, axis=0), axis=1)


def zero_chords(q: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Indices k (1..M) where point k repeats point k - 1 (chord length <= ``tol``)."""
    return np.flatnonzero(chord_lengths(q) <= tol) + 1


def chord_length_parameters(q: np.ndarray, domain: tuple[float, float] = (0.0, 1.0)) -> np.ndarray:
    """Normalized chord-length parameters ``u_bar`` (Eq. 3.31-3.32), shape (M + 1,).

    ``u_bar_0 = u_0`` and ``u_bar_M = u_m`` exactly; interior values are the cumulative chord
    length over the total ``S_c`` (Eq. 3.31), mapped onto ``domain``.

    Raises
    ------
    InputError
        if a chord has zero length (the parameters would repeat; see :func:`zero_chords`).
    """
    q = np.asarray(q, dtype=float)
    d = chord_lengths(q)
    zero = np.flatnonzero(d == 0.0)
    if zero.size:
        k = int(zero[0]) + 1
        raise InputError(f"points {k - 1} and {k} coincide (zero chord); chord-length parameters need distinct "
                         f"consecutive points")
    s = np.concatenate(([0.0], np.cumsum(d)))
    u0, um = domain
    u = u0 + (um - u0) * s / s[-1]  # Eq. 3.32
    u[0], u[-1] = u0, um
    return u
