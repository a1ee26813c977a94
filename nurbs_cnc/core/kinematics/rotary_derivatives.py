"""u-derivatives of the rotary positions A(u), C(u) from those of the tool orientation O(u).

Eq. 4.47-4.49 differentiate arccos(O_k) and atan2(O_i, O_j). Both are singular on the C axis
(1/sqrt(1 - O_k^2) and 1/(O_i^2 + O_j^2)) even where A(u) itself is smooth, and Eq. 4.49 stops at
the first order. Here the same derivatives come from differentiating Eq. 4.32, O = f(A, C), and
projecting onto the orthonormal tangent frame of the unit sphere at O,

    e_a = df/dA = [cos A sin C, cos A cos C, -sin A],  e_c = [cos C, -sin C, 0],  df/dC = sin A e_c,

which splits O^(n) = e_a A^(n) + sin A e_c C^(n) + (terms in lower derivatives). For unit O this is
identical to Eq. 4.47-4.49 (A' = e_a.O' = -O_k'/sqrt(1 - O_k^2) on the positive branch), holds on
either branch without sign bookkeeping, and leaves A's derivatives finite at the pole. The
printed 3rd-order chain of Eq. 4.47 misses a factor dO_k/du in its middle term.

At a flagged pole sample (sin A = 0) the e_c equation of order n only constrains C^(n-1);
differentiating it once more (l'Hopital) gives, with kappa = cos A = +-1,

    C'  = kappa (e_c.O'') / (2 A'),    C'' = (kappa (e_c.O''') - 3 A'' C') / (3 A'),

the derivatives of the smooth solution through the pole. C''' would need O'''' and is returned
as 0 there; where A' = 0 too (the tool axis at rest on the C axis) C is held and C' = C'' = 0.
"""
from __future__ import annotations

import numpy as np


def rotary_derivatives(O_derivs: np.ndarray, a: np.ndarray, c: np.ndarray, singular: np.ndarray,
                       rest_tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """A and C with their 1st-3rd u-derivatives, each (4, N).

    O_derivs: (4, N, 3) unit orientation and its u-derivatives; a, c: (N,) rotary positions of the
    chosen branch [rad]; singular: (N,) pole flags. ``rest_tol`` [rad/u]: |A'| at or below it on a
    pole sample means the tool axis rests there.
    """
    sa, ca, sc, cc = np.sin(a), np.cos(a), np.sin(c), np.cos(c)
    Ox, Oy, Oz = O_derivs[1:, :, 0], O_derivs[1:, :, 1], O_derivs[1:, :, 2]
    # Projections of the 1st-3rd derivatives of O on e_a and e_c (see the module docstring).
    pa1, pa2, pa3 = ca * (sc * Ox + cc * Oy) - sa * Oz
    pc1, pc2, pc3 = cc * Ox - sc * Oy

    regular = ~singular
    safe_sa = np.where(regular, sa, 1.0)
    moving = singular & (np.abs(pa1) > rest_tol)
    safe_a1 = np.where(moving, pa1, 1.0)

    a1 = pa1
    # Eq. 4.49 in the tangent frame: sin A C' = e_c.O'.
    c1 = np.where(regular, pc1 / safe_sa, np.where(moving, ca * pc2 / (2.0 * safe_a1), 0.0))
    # 2nd order: the geodesic terms of the sphere, A'' - sin A cos A C'^2 and sin A C'' + 2 cos A A' C'.
    a2 = pa2 + sa * ca * c1 ** 2
    c2 = np.where(regular, (pc2 - 2.0 * ca * a1 * c1) / safe_sa,
                  np.where(moving, (ca * pc3 - 3.0 * a2 * c1) / (3.0 * safe_a1), 0.0))
    # 3rd order: d^3 f = f_i q_i''' + 3 f_ij q_i'' q_j' + f_ijk q_i' q_j' q_k' projected on e_a, e_c.
    a3 = pa3 + 3.0 * sa * ca * c1 * c2 + a1 ** 3 + 3.0 * ca ** 2 * a1 * c1 ** 2
    c3 = np.where(regular, (pc3 - 3.0 * ca * (a1 * c2 + a2 * c1) + 3.0 * sa * a1 ** 2 * c1 + sa * c1 ** 3) / safe_sa,
                  0.0)
    return np.stack([a, a1, a2, a3]), np.stack([c, c1, c2, c3])
