"""Fitting the multi-segment feed correction polynomial to the (u_i, s_i) table (Sec. 4.2.2).

For one run of table points i = 0..N_Sigma (Fig. 4.2):

1. normalize the displacement, sigma_i = (s_i - s_0) / (s_N - s_0)                  # Eq. 4.9
2. least squares of u_i on the 7th-order polynomial in sigma (Eq. 4.11-4.12) subject to the six
   boundary constraints on u, u_s, u_ss at both ends (Eq. 4.13-4.14), by Lagrange multipliers:
   the KKT system of Eq. 4.15-4.16;
3. accept when MSE < eps_MSE (Eq. 4.17) and u_hat is monotone on [0, 1] (Eq. 4.18); otherwise
   split the run into two halves at its middle table point and fit each, left half first.

Because adjacent segments share their end point and take u, u_s, u_ss there from the curve
(Eq. 4.13), the joints are C2 in s by construction.

The KKT system of Eq. 4.16 is solved in its null-space form. L (Eq. 4.14) is the same 6 x 8
matrix for every segment, so every feasible theta is H xi + Z c: H xi the quintic Hermite
interpolant of the six boundary values and Z the two polynomials sigma^3 (1 - sigma)^3 and
sigma^4 (1 - sigma)^3, which vanish with their first two derivatives at both ends (null(L)). Both
have coefficients that are multiples of 1/2, exact in binary, so the constraints hold to rounding
of xi itself; the remaining least squares in c is (N + 1) x 2, solved by QR. It is the same
minimizer as Eq. 4.16 without squaring the condition number of the Vandermonde matrix (the tests
compare both).

Monotonicity (Eq. 4.18) is decided on the minimum of u_sigma over [0, 1] - taken at the ends
and at the stationary points of u_sigma (the roots of u_sigma_sigma) - instead of classifying
the computed roots of u_sigma as real or complex: u_sigma > 0 on [0, 1] holds exactly when
Eq. 4.18 has no root there, and the minimum test needs no threshold on imaginary parts.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from nurbs_cnc.core.errors import ConvergenceError, InputError
from nurbs_cnc.core.interpolation.fcp import N_COEFFICIENTS, ORDER, FeedCorrectionPolynomial

__all__ = ["LOOSEST_EPS_MSE", "MIN_SEGMENT_POINTS", "boundary_slopes", "constraint_matrix",
           "fit_feed_correction", "fit_segment", "is_monotone", "tightest_feed_correction"]

# A run is halved only while both halves keep at least as many table points as the polynomial
# has coefficients; below that the thesis' diagnosis applies (eps_S too loose or eps_MSE too tight).
MIN_SEGMENT_POINTS = N_COEFFICIENTS


def constraint_matrix() -> np.ndarray:
    """L of Eq. 4.14, shape (6, 8): u, u_sigma, u_sigma_sigma at sigma = 0 and sigma = 1."""
    powers = np.arange(ORDER, -1, -1, dtype=float)          # 7 .. 0 (theta is highest first)
    L = np.zeros((6, N_COEFFICIENTS))
    L[0, -1] = 1.0                                           # u(0) = a_7
    L[1, -2] = 1.0                                           # u_sigma(0) = a_6
    L[2, -3] = 2.0                                           # u_sigma_sigma(0) = 2 a_5
    L[3] = 1.0                                               # u(1) = sum a_k
    L[4] = powers                                            # u_sigma(1) = sum (7 - k) a_k
    L[5] = powers * (powers - 1.0)                           # u_sigma_sigma(1)
    return L


# Quintic Hermite basis for [u(0), u_sigma(0), u_sigma_sigma(0), u(1), u_sigma(1), u_sigma_sigma(1)],
# columns = basis functions, rows = coefficients of sigma^7 .. sigma^0 (theta's order).
_H = np.array([
    # H0    H1    H2     H3     H4    H5
    [0.0,   0.0,  0.0,   0.0,   0.0,  0.0],    # sigma^7
    [0.0,   0.0,  0.0,   0.0,   0.0,  0.0],    # sigma^6
    [-6.0, -3.0, -0.5,   6.0,  -3.0,  0.5],    # sigma^5
    [15.0,  8.0,  1.5, -15.0,   7.0, -1.0],    # sigma^4
    [-10.0, -6.0, -1.5, 10.0,  -4.0,  0.5],    # sigma^3
    [0.0,   0.0,  0.5,   0.0,   0.0,  0.0],    # sigma^2
    [0.0,   1.0,  0.0,   0.0,   0.0,  0.0],    # sigma^1
    [1.0,   0.0,  0.0,   0.0,   0.0,  0.0],    # sigma^0
])
# null(L): sigma^3 (1 - sigma)^3 and sigma^4 (1 - sigma)^3, highest power first.
_Z = np.array([[0.0, -1.0, 3.0, -3.0, 1.0, 0.0, 0.0, 0.0],
               [-1.0, 3.0, -3.0, 1.0, 0.0, 0.0, 0.0, 0.0]]).T
_POWERS = np.arange(ORDER, -1, -1)


def _hermite(sigma: np.ndarray) -> np.ndarray:
    """The six Hermite basis functions at sigma, shape (N, 6)."""
    s2 = sigma * sigma
    s3 = s2 * sigma
    m = 1.0 - sigma
    m3 = m * m * m
    return np.column_stack([
        m3 * (1.0 + 3.0 * sigma + 6.0 * s2),          # H0
        m3 * sigma * (1.0 + 3.0 * sigma),             # H1
        0.5 * m3 * s2,                                # H2
        s3 * (10.0 - 15.0 * sigma + 6.0 * s2),        # H3
        s3 * (-4.0 + 7.0 * sigma - 3.0 * s2),         # H4
        0.5 * s3 * m * m,                             # H5
    ])


def boundary_slopes(curve, u) -> tuple[np.ndarray, np.ndarray]:
    """u_s = 1 / |C'| [1/mm] and u_ss = -(C' . C'') / |C'|^4 [1/mm^2] at the parameters u (Eq. 4.13)."""
    D = curve.derivatives(np.asarray(u, dtype=float), 2)
    d1, d2 = D[1], D[2]
    speed2 = np.einsum("ij,ij->i", d1, d1)
    bad = np.flatnonzero(~(speed2 > 0))
    if bad.size:
        raise InputError(f"|C'(u)| = 0 at u = {float(np.asarray(u)[bad[0]])!r} (table point {int(bad[0])}): "
                         "the parameterization is singular there and u(s) has no finite slope")
    u_s = 1.0 / np.sqrt(speed2)
    u_ss = -np.einsum("ij,ij->i", d1, d2) / (speed2 * speed2)
    return u_s, u_ss


def fit_segment(sigma: np.ndarray, u: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, float]:
    """Constrained least squares of one segment (Eq. 4.11-4.16).

    Parameters
    ----------
    sigma, u : ndarray, shape (N + 1,)
        Normalized displacements (Eq. 4.9) and table parameters.
    xi : ndarray, shape (6,)
        Right side of Eq. 4.14: [u^init, dS u_s^init, dS^2 u_ss^init, u^final, dS u_s^final,
        dS^2 u_ss^final] with dS = s_N - s_0.

    Returns
    -------
    theta : ndarray, shape (8,), highest power first; mse : float (Eq. 4.17).
    """
    base = sigma**3 * (1.0 - sigma) ** 3
    A = np.column_stack([base, base * sigma])                # Phi Z, evaluated in factored form
    c, *_ = scipy.linalg.lstsq(A, u - _hermite(sigma) @ xi, lapack_driver="gelsy", check_finite=False)
    theta = _H @ xi + _Z @ c                                 # satisfies L theta = xi (Eq. 4.14)
    e = u - np.polyval(theta, sigma)                         # the stored polynomial's error (Eq. 4.11)
    return theta, float(e @ e / e.size)                      # Eq. 4.12, 4.17


def is_monotone(theta: np.ndarray) -> bool:
    """u_hat strictly increasing on sigma in [0, 1] (Eq. 4.18)."""
    d1 = theta[:-1] * _POWERS[:-1]                           # u_sigma, degree 6
    d2 = d1[:-1] * _POWERS[1:-1]                             # u_sigma_sigma, degree 5
    roots = np.roots(d2) if np.any(d2) else np.empty(0)
    x = roots.real[(roots.real > 0.0) & (roots.real < 1.0)]
    candidates = np.concatenate(([0.0, 1.0], x))
    return bool(np.polyval(d1, candidates).min() > 0.0)


def _xi(u0, u1, us0, us1, uss0, uss1, dS) -> np.ndarray:
    return np.array([u0, dS * us0, dS * dS * uss0, u1, dS * us1, dS * dS * uss1])  # Eq. 4.14


def fit_feed_correction(curve, arc_table, eps_mse: float = 1e-12) -> FeedCorrectionPolynomial:
    """Fit the multi-segment feed correction polynomial of ``curve`` to its (u_i, s_i) table.

    Parameters
    ----------
    curve : NurbsCurve
        The tool-tip (lower) spline the table was computed on; supplies u_s, u_ss (Eq. 4.13).
    arc_table : ArcLengthTable
        The (u_i, s_i) table of the adaptive quadrature (Sec. 3.5): ``u``, ``s`` (mm).
    eps_mse : float
        Mean square tolerance of Eq. 4.17 in [u]^2 (> 0). Tighter means more segments. It is in
        the curve parameter's units: for a domain other than [0, 1] scale it by (u_m - u_0)^2.

    Returns
    -------
    FeedCorrectionPolynomial whose segments all meet eps_mse and are monotone; attach it to the
    toolpath document with its ``to_dict()`` (the ``feed_correction`` section).

    Raises
    ------
    InputError
        eps_mse not a finite number > 0; a table that is not strictly increasing in s, too
        short, or off the curve's domain; |C'(u)| = 0 at a table point.
    ConvergenceError
        eps_mse too tight for the table (Sec. 4.2.2): a run that still fails cannot be halved
        without dropping below MIN_SEGMENT_POINTS points. ``best`` holds the polynomial with
        that run's last fit in place (its ``mse`` shows where eps_mse is missed).
    """
    if isinstance(eps_mse, bool) or not isinstance(eps_mse, (int, float, np.floating)) or not np.isfinite(eps_mse) \
            or eps_mse <= 0:
        raise InputError(f"eps_mse must be a finite number > 0 ([u]^2, Eq. 4.17), got {eps_mse!r}")
    eps_mse = float(eps_mse)
    u = np.asarray(getattr(arc_table, "u", None), dtype=float) if arc_table is not None else None
    s = np.asarray(getattr(arc_table, "s", None), dtype=float) if arc_table is not None else None
    if u is None or s is None or u.ndim != 1 or u.shape != s.shape:
        raise InputError("the feed correction fit needs the toolpath's arc-length table (u_i, s_i); none was given")
    if u.size < MIN_SEGMENT_POINTS:
        # Sec. 4.2.2: fewer points than coefficients leave the fit unchecked between the ends.
        raise InputError(f"the (u, s) table has {u.size} points; a 7th-order segment needs at least "
                         f"{MIN_SEGMENT_POINTS} to be checked against - regenerate it with a tighter eps_S")
    steps = np.diff(s)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"the (u, s) table must increase strictly in s: s[{i}] = {float(s[i])!r} <= s[{i - 1}] = "
                         f"{float(s[i - 1])!r} mm (a zero-length piece of the curve)")
    u0, um = curve.domain
    if abs(u[0] - u0) > 1e-12 * max(1.0, abs(u0)) or abs(u[-1] - um) > 1e-12 * max(1.0, abs(um)):
        raise InputError(f"the (u, s) table runs over u = [{float(u[0])!r}, {float(u[-1])!r}], not over the "
                         f"curve domain [{u0!r}, {um!r}]: it belongs to another curve")
    u_s, u_ss = boundary_slopes(curve, u)

    breaks, thetas, mses = [0], [], []
    pending = [(0, u.size - 1)]
    failed = None
    while pending:
        i0, i1 = pending.pop()
        dS = s[i1] - s[i0]
        sigma = (s[i0:i1 + 1] - s[i0]) / dS                                    # Eq. 4.9
        sigma[-1] = 1.0
        theta, mse = fit_segment(sigma, u[i0:i1 + 1], _xi(u[i0], u[i1], u_s[i0], u_s[i1], u_ss[i0], u_ss[i1], dS))
        monotone = is_monotone(theta)
        if mse < eps_mse and monotone:
            breaks.append(i1)
            thetas.append(theta)
            mses.append(mse)
            continue
        if (i1 - i0) // 2 + 1 >= MIN_SEGMENT_POINTS:
            mid = (i0 + i1) // 2
            pending.append((mid, i1))                                           # right half after the left
            pending.append((i0, mid))
            continue
        # Sec. 4.2.2: too few points left to split - eps_S too loose or eps_MSE too tight.
        if failed is None:
            failed = (i0, i1, mse, monotone)
        breaks.append(i1)
        thetas.append(theta)
        mses.append(mse)
    fcp = FeedCorrectionPolynomial(s[breaks], np.array(thetas), u_breaks=u[breaks], eps_mse=eps_mse, mse=mses)
    if failed is not None:
        i0, i1, mse, monotone = failed
        why = f"MSE {mse:.3g} >= eps_MSE" if mse >= eps_mse else "it is not monotone (Eq. 4.18)"
        n_bad = int(np.sum(np.asarray(mses) >= eps_mse))
        raise ConvergenceError(
            f"eps_MSE = {eps_mse:g} is too tight for this (u, s) table (Sec. 4.2.2): the run of table points "
            f"{i0}..{i1} (s = {s[i0]:.6g}..{s[i1]:.6g} mm, {i1 - i0 + 1} points) still fails - {why} - and "
            f"cannot be halved below {MIN_SEGMENT_POINTS} points ({n_bad} segment(s) miss eps_MSE in all). "
            f"Loosen eps_MSE or regenerate the arc-length table with a tighter eps_S.", best=fcp)
    return fcp


# The loosest eps_MSE tightest_feed_correction tries ([u]^2): an RMS parameter error of 1e-3 in u
# is a feed error of the order of per cent, past what a feed correction is for.
LOOSEST_EPS_MSE = 1e-6


def _steps_from(value: float):
    """1, 2, 5 x 10^k from the first one above ``value`` upwards."""
    decade = 10.0 ** np.floor(np.log10(value))
    while True:
        for m in (1.0, 2.0, 5.0):
            if m * decade > value * (1.0 + 1e-9):
                yield m * decade
        decade *= 10.0


def tightest_feed_correction(curve, arc_table, eps_mse: float = 1e-12, *,
                             loosest: float = LOOSEST_EPS_MSE) -> FeedCorrectionPolynomial:
    """:func:`fit_feed_correction` at ``eps_mse`` or, where the (u, s) table cannot support it,
    at the tightest eps_MSE of the 1-2-5 steps above it that it does (up to ``loosest``).

    The returned polynomial's ``eps_mse`` is the one it meets; compare it with the request to tell.
    A fit fails on a too tight eps because a run cannot be halved below MIN_SEGMENT_POINTS table
    points (Sec. 4.2.2), so the search starts at the largest MSE such a run reached.

    Raises
    ------
    ConvergenceError
        no eps_MSE up to ``loosest`` works (a segment that is not monotone, Eq. 4.18): a finer
        arc-length table (a smaller eps_S) is needed.
    """
    try:
        return fit_feed_correction(curve, arc_table, eps_mse)
    except ConvergenceError as error:
        failed = error.best
    mse = np.asarray(failed.mse if failed is not None and failed.mse is not None else [eps_mse], dtype=float)
    start = max(float(mse.max()), float(eps_mse))
    for eps in _steps_from(start):
        if eps > loosest:
            break
        try:
            return fit_feed_correction(curve, arc_table, eps)
        except ConvergenceError as error:
            failed = error.best
    raise ConvergenceError(f"no eps_MSE from {eps_mse:g} up to {loosest:g} gives a monotone feed correction polynomial "
                           f"for this (u, s) table (Sec. 4.2.2, Eq. 4.18): the table is too coarse; regenerate it "
                           f"with a smaller eps_S", best=failed)
