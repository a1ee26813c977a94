"""From curve-parameter derivatives to arc-length derivatives (Eq. 4.44-4.45).

The same third-order chain rule turns s-derivatives into time derivatives (Eq. 4.43) when it is
given (s_dot, s_ddot, s_dddot) instead of (u_s, u_ss, u_sss).
"""
from __future__ import annotations

import numpy as np

from nurbs_cnc.core.errors import DomainError, InputError


def parameter_rates(C_derivs) -> np.ndarray:
    """u_s, u_ss, u_sss (3, N) of the tool tip's arc length s (Eq. 4.45).

    C_derivs: (4, N, 3) C, C', C'', C''' in u (only 1..3 are used) [mm/u^k]; returns [u/mm^k].
    Raises DomainError at a sample where C'(u) = 0 (u(s) is not differentiable there).
    """
    D = np.asarray(C_derivs, dtype=float)
    if D.ndim != 3 or D.shape[0] != 4 or D.shape[1] == 0:
        raise InputError(f"C_derivs must have shape (4, N, dim), got {np.shape(C_derivs)}")
    if not np.all(np.isfinite(D)):
        k = int(np.argwhere(~np.isfinite(D))[0][1])
        raise InputError(f"C_derivs has a non-finite entry at sample {k}")
    C1, C2, C3 = D[1], D[2], D[3]
    speed = np.linalg.norm(C1, axis=1)
    if (speed <= 1e-300).any() or (speed <= 1e-12 * speed.max()).any():
        k = int(np.argmin(speed))
        raise DomainError(f"|C'(u)| = {speed[k]:.3g} at sample {k}: the tool tip stops there, so u(s) has no "
                          "derivative; arc-length rates need a regular curve")
    d12 = np.einsum("ni,ni->n", C1, C2)
    d22_13 = np.einsum("ni,ni->n", C2, C2) + np.einsum("ni,ni->n", C1, C3)
    u_s = 1.0 / speed
    u_ss = -d12 / speed ** 4
    u_sss = 4.0 * d12 ** 2 / speed ** 7 - d22_13 / speed ** 5
    return np.stack([u_s, u_ss, u_sss])


def reparametrize(derivs, rates) -> np.ndarray:
    """Derivatives of Q(u(s)) in s from those in u (Eq. 4.44).

    derivs: (4, N, ...) Q, Q', Q'', Q''' in u; rates: (3, N) u_s, u_ss, u_sss. Returns (4, N, ...)
    Q, Q_s, Q_ss, Q_sss. With rates = (s_dot, s_ddot, s_dddot) this is Eq. 4.43.
    """
    derivs = np.asarray(derivs, dtype=float)
    rates = np.asarray(rates, dtype=float)
    if derivs.ndim < 2 or derivs.shape[0] != 4:
        raise InputError(f"derivs must have shape (4, N, ...), got {derivs.shape}")
    if rates.shape != (3, derivs.shape[1]):
        raise InputError(f"rates must have shape (3, {derivs.shape[1]}) (first, second, third derivative), "
                         f"got {rates.shape}")
    extra = (slice(None),) + (None,) * (derivs.ndim - 2)
    r1, r2, r3 = (r[extra] for r in rates)
    Q, Q1, Q2, Q3 = derivs
    return np.stack([Q, Q1 * r1, Q2 * r1 ** 2 + Q1 * r2, Q3 * r1 ** 3 + 3.0 * Q2 * r1 * r2 + Q1 * r3])


def to_arc_length(derivs, C_derivs) -> np.ndarray:
    """Q, Q_s, Q_ss, Q_sss (4, N, ...) along the tool tip's arc length, from u-derivatives of Q and C."""
    return reparametrize(derivs, parameter_rates(C_derivs))
