"""Toolpath fitting benchmark: control points against scipy's FITPACK (splprep) given the same job,
on the dense toolpath 1 and on every file of the CL corpus, and fit time / peak memory at 300, 10k
and 100k points.

    .venv/bin/python test/benchmarks/bench_fit.py            # everything (~5-10 min on 2 loaded cores)
    .venv/bin/python test/benchmarks/bench_fit.py --quick    # no 100k-point file, no 50k-point corpus file

The job: the tool tip within tol_position = 0.02 mm of every CL point and, for 5-axis data, the
tool axis within tol_orientation = 1 mrad, i.e. the tool-axis point H = 10 mm up the axis within
H x tol_orientation = 0.01 mm, at the same parameter. FITPACK gets both together: splprep on the
6-D points [tip, w (tip + H axis)], w = tol_position / (H tol_orientation), so one smoothing
factor weighs both errors alike; its smoothing factor s is scanned over four decades (the knot count
is not monotone in s) and the fewest knots whose fit meets both at its own parameters count; a file
where no s meets the job is marked 'misses' and left out of the ratios. Ours: read_cl +
fit_toolpath with the default options, which also hold the curve to the polyline between the
points (FITPACK checks nothing there; the 'between' column is ours, both ways).

Targets: dense toolpath 1 (10 000 points) within 1.2 x FITPACK's control points (FITPACK: 16 for
the job, 12 for the tip alone); 10k points in under 5 s; 100k points in under 60 s and 2 GB.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.interpolate import splev, splprep
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[2]
CORPUS = ROOT / "test" / "data" / "cl"
TOL, TOL_O, H = 0.02, 1e-3, 10.0


# -- the peer ---------------------------------------------------------------------------------------
def _fitpack_errors(tck, u, q, O):
    C = np.array(splev(u, tck)).T
    tip = np.linalg.norm(C[:, :3] - q, axis=1).max()
    if O is None:
        # the tip alone: the distance to the curve, as a dense sampling measures it
        dense = np.array(splev(np.linspace(0, 1, max(200_001, 20 * q.shape[0])), tck)).T
        return cKDTree(dense).query(q)[0].max(), 0.0
    axis = C[:, 3:] / (TOL / (H * TOL_O)) - C[:, :3]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return tip, float(np.arccos(np.clip(np.sum(axis * O, axis=1), -1, 1)).max())


SCAN = 33  # values of s, log-spaced over m tol^2 x [1e-4, 10]


def fitpack(q: np.ndarray, O: np.ndarray | None):
    """(coefficients or 0 when no s meets the job, fit seconds at the best s, search seconds)."""
    X = q if O is None else np.hstack([q, (TOL / (H * TOL_O)) * (q + H * O)])
    m = X.shape[0]

    def fit(s):
        with warnings.catch_warnings():  # FITPACK's own "s too small" notes, at the small end of the scan
            warnings.simplefilter("ignore", RuntimeWarning)
            return splprep(X.T, s=s, k=3, nest=m + 4, quiet=1)

    start = time.perf_counter()
    best = None
    for s in np.logspace(np.log10(m * TOL**2 * 1e-4), np.log10(m * TOL**2 * 10), SCAN):
        tck, u = fit(s)
        n = len(tck[0]) - 4
        tip, angle = _fitpack_errors(tck, u, q, O)
        if tip <= TOL and angle <= TOL_O and (best is None or n < best[0]):
            best = (n, s)
    search = time.perf_counter() - start
    if best is None:
        return 0, float("nan"), search
    t = time.perf_counter()
    fit(best[1])
    return best[0], time.perf_counter() - t, search


# -- ours, in a fresh process (peak RSS) ----------------------------------------------------------------
def child(path: str) -> None:
    start = time.perf_counter()
    from nurbs_cnc.core.fitting import FitOptions, fit_toolpath
    from nurbs_cnc.io.cl_files import read_cl

    imported = time.perf_counter()
    cl = read_cl(path)
    read = time.perf_counter()
    result = fit_toolpath(cl, FitOptions())
    done = time.perf_counter()
    r = result.report
    print(json.dumps({"import_s": imported - start, "read_s": read - imported, "fit_s": done - read,
                      "status": r.status, "control_points": r.control_points, "passes": len(r.history),
                      "max_error": r.max_error, "max_orientation_error": r.max_orientation_error,
                      "between": None if r.max_deviation is None else max(r.max_deviation, r.max_polyline_deviation),
                      "points": cl.n_points,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))


def ours(path: Path) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(path)], capture_output=True, text=True,
                         check=True, env=dict(os.environ))
    return json.loads(out.stdout.strip().splitlines()[-1])


def _row(label, row, peer, width=34):
    n_fp, t_fp, search = peer
    ratio = f"{row['control_points'] / n_fp:6.2f}" if n_fp else "      "
    between = "-" if row["between"] is None else f"{row['between']:.4f}"
    fp = f"{n_fp:>7d}" if n_fp else ("misses" if search == search else "     -")
    print(f"  {label:<{width}} {row['points']:>7d} {row['status']:>13} {row['control_points']:>6d} {fp:>7} "
          f"{ratio} {row['max_error']:>8.4f} {between:>8} {row['fit_s']:>7.2f} {t_fp:>8.3f} {search:>8.2f} "
          f"{row['peak_rss_mb']:>7.0f}", flush=True)


HEADER = (f"  {'file':<34} {'points':>7} {'status':>13} {'ours':>6} {'FITPACK':>7} {'ratio':>6} {'err mm':>8} "
          f"{'between':>8} {'fit s':>7} {'FP fit s':>8} {'FP srch':>8} {'peak MB':>7}")


def dense_toolpath1(tmp: Path) -> None:
    from nurbs_cnc.examples import toolpath1
    from nurbs_cnc.io.cl_files import format_csv

    print("Part 1: dense toolpath 1 (10 000 points), the joint job and the tip alone")
    print(HEADER)
    cl = toolpath1.cl_data(10_000)
    path = tmp / "toolpath1_10000.csv"
    path.write_text(format_csv(cl))
    row = ours(path)
    _row("toolpath1, tip + tool axis", row, fitpack(cl.positions, cl.tool_axes))
    tip = tmp / "toolpath1_10000_tip.csv"
    tip.write_text(format_csv(type(cl)(positions=cl.positions)))
    _row("toolpath1, tip alone", ours(tip), fitpack(cl.positions, None))
    print("  target: ours <= 1.2 x FITPACK's on the joint job")


def corpus(quick: bool) -> None:
    from nurbs_cnc.io.cl_files import read_cl

    sys.path.insert(0, str(CORPUS))
    from make_corpus import CASES

    print("\nPart 2: the CL corpus (test/data/cl), default options; FITPACK on the same job")
    print(HEADER)
    ratios = []
    for case in CASES:
        path = CORPUS / case.name
        cl = read_cl(path)
        if quick and cl.n_points > 20_000:
            continue
        row = ours(path)
        peer = fitpack(cl.positions, cl.tool_axes)
        _row(case.name, row, peer)
        if row["status"] == "converged" and peer[0]:
            ratios.append(row["control_points"] / peer[0])
    print(f"  control points / FITPACK's over the converged files: median {np.median(ratios):.2f}, "
          f"max {np.max(ratios):.2f} (sharp_corner_pocket is expected to fail: a genuine corner)")


def sizes(tmp: Path, quick: bool) -> None:
    from nurbs_cnc.examples import toolpath1
    from nurbs_cnc.io.cl_files import format_csv

    print("\nPart 3: time and peak memory, toolpath 1 (tip + tool axis) at 300, 10k and 100k points")
    print(HEADER)
    for n in (300, 10_000) if quick else (300, 10_000, 100_000):
        cl = toolpath1.cl_data(n)
        path = tmp / f"toolpath1_{n}.csv"
        path.write_text(format_csv(cl))
        row = ours(path)
        peer = fitpack(cl.positions, cl.tool_axes) if n <= 10_000 else (0, float("nan"), float("nan"))
        _row(f"toolpath1, {n} pts", row, peer)
    print("  targets: 10k points < 5 s; 100k points < 60 s and < 2048 MB (peak RSS includes numpy/scipy, "
          "~90 MB); FITPACK's search on 100k points is skipped (minutes)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="no 100k-point file, no 50k-point corpus file")
    parser.add_argument("--child", metavar="FILE", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child)
        return
    import scipy

    print(f"numpy {np.__version__}, scipy {scipy.__version__}, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        dense_toolpath1(Path(tmp))
        corpus(args.quick)
        sizes(Path(tmp), args.quick)


if __name__ == "__main__":
    main()
