"""The fit objectives as sparse quadratic forms in the stacked control points (Eq. 3.38, 3.61, 3.65).

For fixed parameters ``u_bar`` every objective of Eq. 3.66 is quadratic in the control points P
(shape (n + 1, d)). They are assembled over the stacked vector ``x = P.reshape(-1)`` (point-major:
``x[d i + a] = P[i, a]``), so the chord-error projections ``(I - D_k)``, which couple the
coordinates, fit in naturally and every Hessian stays banded:

    J(x) = 1/2 x^T H x - g^T x + c.

* J_L, the point error (Eq. 3.38): ``H = Phi^T Phi (x) I_d``.
* J_Q, the chord error (Eq. 3.60-3.61): the integral of the chord-normal error over chord k is
  ``(I - D_k) (P^T K_Nk^T - du_k q_k)`` with ``K_Nk = int_{u_k}^{u_k+1} N(u) du`` (Eq. 3.62,
  computed exactly) and ``D_k = t_k t_k^T`` the projection on the unit chord t_k (Fig. 3.10).
  As ``I - D_k`` is a symmetric projection, ``H = sum_k K_Nk^T K_Nk (x) (I - t_k t_k^T)``
  ``= K_N^T K_N (x) I_d - T^T T`` with ``T[k, d i + a] = K_N[k, i] t_k[a]``: one sparse product
  over all chords at once.
* J_K, the jerk (Eq. 3.65): ``H = K (x) I_d``, ``K = int N_uuu^T N_uuu du`` (the Gram matrix).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from nurbs_cnc.core.geometry import basis_integral, design_matrix, gram_matrix

__all__ = ["QuadraticForm", "point_objective", "chord_objective", "jerk_objective", "chord_directions"]


@dataclass(frozen=True)
class QuadraticForm:
    """``J(x) = 1/2 x^T H x - g^T x + c`` over the stacked control points.

    Attributes
    ----------
    hessian : scipy.sparse.csr_array, shape (N, N)
        H, symmetric positive semi-definite; N = d (n + 1).
    linear : ndarray, shape (N,)
        g.
    constant : float
        c, so that J is the objective's value (not just its minimizer).
    """

    hessian: sp.csr_array
    linear: np.ndarray
    constant: float = 0.0

    def __add__(self, other: "QuadraticForm") -> "QuadraticForm":
        return QuadraticForm(sp.csr_array(self.hessian + other.hessian), self.linear + other.linear,
                             self.constant + other.constant)

    def scaled(self, weight: float) -> "QuadraticForm":
        return QuadraticForm(sp.csr_array(weight * self.hessian), weight * self.linear, weight * self.constant)

    def value(self, x: np.ndarray) -> float:
        x = np.asarray(x, dtype=float).reshape(-1)
        return float(0.5 * x @ (self.hessian @ x) - self.linear @ x + self.constant)


def _kron_identity(A: sp.spmatrix, d: int) -> sp.csr_array:
    return sp.csr_array(sp.kron(A, sp.identity(d, format="csr"), format="csr"))


def point_objective(knots, degree: int, u_bar, q) -> QuadraticForm:
    """J_L = 1/2 |q - Phi P|^2 (Eq. 3.37-3.38) at the data parameters ``u_bar`` (M + 1,); q (M + 1, d)."""
    q = np.asarray(q, dtype=float)
    Phi = design_matrix(knots, degree, u_bar)
    H = _kron_identity(Phi.T @ Phi, q.shape[1])
    return QuadraticForm(H, np.asarray(Phi.T @ q).reshape(-1), 0.5 * float(np.sum(q * q)))


def chord_directions(q: np.ndarray) -> np.ndarray:
    """Unit chords t_k = (q_{k+1} - q_k) / |...|, shape (M, d); a zero chord gets t = 0 (D_k = 0)."""
    chords = np.diff(q, axis=0)
    length = np.linalg.norm(chords, axis=1, keepdims=True)
    return np.divide(chords, length, out=np.zeros_like(chords), where=length > 0)


def chord_objective(knots, degree: int, u_bar, q) -> QuadraticForm:
    """J_Q = 1/2 sum_k |(I - D_k)(K_Nk P - du_k q_k)|^2 over the M chords (Eq. 3.60-3.61)."""
    q = np.asarray(q, dtype=float)
    u_bar = np.asarray(u_bar, dtype=float)
    d = q.shape[1]
    KN = sp.coo_array(basis_integral(knots, degree, u_bar[:-1], u_bar[1:]))  # Eq. 3.62, rows K_Nk
    t = chord_directions(q)
    n_cols = KN.shape[1] * d
    # T[k, d i + a] = K_N[k, i] t_k[a]
    rows = np.repeat(KN.row, d)
    cols = (d * KN.col[:, None] + np.arange(d)).reshape(-1)
    vals = (KN.data[:, None] * t[KN.row]).reshape(-1)
    T = sp.csr_array((vals, (rows, cols)), shape=(KN.shape[0], n_cols))
    KNc = sp.csr_array(KN)
    H = _kron_identity(KNc.T @ KNc, d) - T.T @ T
    # B_ek = du_k (I - D_k) q_k (Eq. 3.61); since (I - D_k) is idempotent, g = sum_k K_Nk^T (x) B_ek.
    du = np.diff(u_bar)
    qk = q[:-1]
    B = du[:, None] * (qk - np.sum(qk * t, axis=1, keepdims=True) * t)
    g = np.asarray(KNc.T @ B).reshape(-1)
    H = sp.csr_array(0.5 * (H + H.T))
    return QuadraticForm(H, g, 0.5 * float(np.sum(B * B)))


def jerk_objective(knots, degree: int, d: int) -> QuadraticForm:
    """J_K = 1/2 P^T K P, K = int N_uuu^T N_uuu du (Eq. 3.65-3.66), for d coordinates."""
    K = gram_matrix(knots, degree, nu=3)
    return QuadraticForm(_kron_identity(K, d), np.zeros(K.shape[0] * d), 0.0)
