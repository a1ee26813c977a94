"""The CL corpus (test/data/cl, written by make_corpus.py the way CAM systems write CL data) and
random smooth curves, fitted with the default options and checked independently: scipy's BSpline
from the written document against the polyline, both ways (independent.py)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from independent import allowance, check

from nurbs_cnc.core.fitting import FitOptions, FitStatus, fit_toolpath
from nurbs_cnc.io.cl_files import read_cl
from nurbs_cnc.io.toolpath_document import ToolpathDocument, from_fit

CORPUS = Path(__file__).resolve().parents[2] / "data" / "cl"
sys.path.insert(0, str(CORPUS))
from make_corpus import CASES  # noqa: E402

TOL, TOL_O = 0.02, 1e-3


@pytest.mark.parametrize("case", [c for c in CASES if c.expect == "converged"], ids=lambda c: c.name)
def test_corpus_file_fits_with_the_defaults_and_holds_the_rule(case, tmp_path):
    cl = read_cl(CORPUS / case.name)
    result = fit_toolpath(cl, FitOptions())
    assert result.ok, result.report.message
    r = result.report
    assert r.closed == case.closed and r.max_error <= TOL
    if cl.tool_axes is not None:
        assert r.max_orientation_error <= TOL_O
    path = tmp_path / "fit.json"
    from_fit(result, arc_eps=1e-9).to_file(path)            # what a user gets, read back
    measured = check(ToolpathDocument.from_file(path), cl.positions, cl.tool_axes, tol=TOL, tol_orientation=TOL_O)
    assert measured.point_error <= TOL + 1e-4
    assert measured.worst_ratio <= 1.0, measured
    if cl.tool_axes is not None:
        assert measured.axis_ratio <= 1.0, measured
    # The report's deviations are what an independent sampling finds.
    assert measured.curve_to_polyline == pytest.approx(r.max_deviation, abs=5e-3)
    assert measured.polyline_to_curve == pytest.approx(r.max_polyline_deviation, abs=5e-3)


def test_a_sharp_corner_fails_and_the_message_names_it():
    """The square pocket's G1 corners (90 deg): no smooth curve follows them within 0.02 mm; the fit
    says so, names a corner point and its file line, and is never a toolpath to run."""
    cl = read_cl(CORPUS / "sharp_corner_pocket.apt")
    result = fit_toolpath(cl, FitOptions())
    assert not result.ok and result.status in (FitStatus.MAX_CONTROL_POINTS, FitStatus.STALLED,
                                               FitStatus.OUT_OF_BOUNDS)
    message = result.report.message
    assert "the program turns 90 deg at point" in message and "a sharp corner" in message
    corner = int(message.split("the program turns 90 deg at point ")[1].split(":")[0])
    assert corner in (4, 8, 12, 16) or corner == 0                # the corners of 4 chords per side
    assert "--tol-position" in message


def _turns(q):
    a, b = np.diff(q, axis=0)[:-1], np.diff(q, axis=0)[1:]
    cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1, 1)))


def _random_curve(rng):
    """A smooth 3-D curve sampled as a smooth curve is: a few Fourier modes, 10 mm to 2 m across, 50
    to 3000 points with the density varying along it, noise below the tolerance, and no point where
    it turns by more than 20 deg (a curve that does is redrawn: it has a cusp at that sampling)."""
    while True:
        q = _draw(rng)
        if _turns(q).max() <= 20.0:
            return q


def _draw(rng):
    n = int(rng.integers(50, 3000))
    modes = int(rng.integers(1, 5))
    t = np.linspace(0.0, 1.0, 20001)
    size = 10.0 ** rng.uniform(1.0, np.log10(2000.0))
    C = np.zeros((t.size, 3))
    for k in range(1, modes + 1):
        a, phase = rng.normal(size=3) / k ** 1.5, rng.uniform(0, 2 * np.pi, 3)
        C += a * np.sin(2 * np.pi * k * t[:, None] * rng.uniform(0.3, 1.0) + phase)
    C += np.outer(t, rng.normal(size=3))
    C *= size / np.ptp(C, axis=0).max()
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(C, axis=0), axis=1))))
    density = 1.0 + 0.8 * np.sin(2 * np.pi * rng.uniform(1, 3) * t + rng.uniform(0, 6))
    target = np.interp(np.linspace(0, 1, n), np.cumsum(density) / density.sum(), s)
    q = np.column_stack([np.interp(target, s, C[:, i]) for i in range(3)])
    noise = rng.normal(size=q.shape)
    q += 0.3 * TOL * noise / np.maximum(np.linalg.norm(noise, axis=1, keepdims=True), 1.0)
    return q


@pytest.mark.parametrize("seed", range(10))
def test_random_smooth_curves_with_noise_fit_with_the_defaults_within_the_rule(seed):
    rng = np.random.default_rng(20240 + seed)
    q = _random_curve(rng)
    chords = np.linalg.norm(np.diff(q, axis=0), axis=1)
    q = q[np.r_[True, chords > 1e-6]]
    result = fit_toolpath(q, FitOptions())
    assert result.ok, result.report.message
    measured = check(from_fit(result, arc_eps=1e-9), q, tol=TOL, closed=False)
    assert measured.point_error <= TOL + 1e-4
    assert measured.worst_ratio <= 1.0, (seed, measured, float(allowance(q, False).max()))
