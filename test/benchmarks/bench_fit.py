"""Toolpath fitting benchmark: control points and time at equal tolerance against FITPACK and geomdl,
and fit time / peak memory for 300, 10k and 100k-point CL files.

    .venv/bin/python test/benchmarks/bench_fit.py            # everything (~2-4 min on 2 cores)
    .venv/bin/python test/benchmarks/bench_fit.py --quick    # skip the 100k-point files

Part 1 (toolpath 1, the spiral): every fitter gets the same tool-tip points and the same target,
e_max = 0.02 mm, measured the same way for all (largest distance of a data point to a dense
sampling of the fitted curve). Peers, cubic like ours:
  * scipy FITPACK ``splprep`` (smoothing spline; the smoothing ``s`` is bisected to the largest
    value meeting e_max, which gives the fewest knots FITPACK reaches for that tolerance);
  * scipy ``make_splprep`` (the same algorithm, new interface), same search;
  * geomdl ``fitting.approximate_curve`` (least squares with a fixed count; the smallest count
    meeting e_max is bisected).
Times are for one fit at the found setting (best of 3) and, for the peers, the whole search.

Part 2: CL files written as CSV and fitted by ``read_cl`` + ``fit_toolpath`` in a fresh
process each (peak RSS from getrusage): toolpath 1 sampled at 300 / 10k / 100k points
(orientation, thesis settings) and the spiral's tool tip continued at 50 points per turn (2 to
2000 turns, positions only, quintic). Targets: toolpath 1 under 1 s; 100k points under 60 s
and 2 GB. Peer in the same run: FITPACK splprep on the same points at the same e_max.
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
from pathlib import Path

import numpy as np
from scipy.interpolate import make_splprep, splev, splprep
from scipy.spatial import cKDTree

E_MAX = 0.02
DENSE = 200_001


def max_error(points: np.ndarray, sample) -> float:
    """Largest distance of a data point to a dense sampling of the curve, mm."""
    C = sample(np.linspace(0.0, 1.0, DENSE))
    return float(cKDTree(C).query(points)[0].max())


def best_time(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


# -- peers ----------------------------------------------------------------------------------------
def fitpack(points: np.ndarray, maker: str = "splprep"):
    """Largest smoothing s meeting E_MAX (bisection on log s): (n coefficients, error, fit time, search time).

    If even the smallest s of the bracket misses E_MAX, that fit is returned (its error > E_MAX shows it).
    """
    m = points.shape[0]

    def fit(s):
        if maker == "splprep":
            tck, _ = splprep(points.T, s=s, k=3, nest=m + 4)
            return tck, (lambda u: np.array(splev(u, tck)).T), len(tck[0]) - 4
        spl, _ = make_splprep(points.T, s=s, k=3)
        return spl, (lambda u: spl(u).T), spl.c.shape[-1] if spl.c.shape[0] == 3 else spl.c.shape[0]

    start = time.perf_counter()
    # s is a bound on the sum of squared residuals: the answer lies near m e_max^2 / (a few).
    # Far below, FITPACK places thousands of knots and slows down; far above, the spline is a line.
    lo, hi = np.log10(m * E_MAX**2 * 1e-4), np.log10(m * E_MAX**2 * 10)
    best = fit(10.0**lo)
    if max_error(points, best[1]) > E_MAX:
        # FITPACK cannot reach e_max here at all (seen on the 200-turn spiral): report its best.
        return best[2], max_error(points, best[1]), best_time(lambda: fit(10.0**lo), repeat=1), \
            time.perf_counter() - start
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        candidate = fit(10.0**mid)
        if max_error(points, candidate[1]) <= E_MAX:
            lo, best = mid, candidate
        else:
            hi = mid
    search = time.perf_counter() - start
    s = 10.0**lo
    return best[2], max_error(points, best[1]), best_time(lambda: fit(s)), search


def geomdl_fit(points: np.ndarray):
    """Smallest control-point count meeting E_MAX by bisection: (count, error, fit time, search time)."""
    from geomdl import fitting

    pts = points.tolist()

    def fit(n):
        curve = fitting.approximate_curve(pts, 3, ctrlpts_size=n)
        return curve, (lambda u: np.array(curve.evaluate_list(u.tolist())))

    def error(n):
        curve = fitting.approximate_curve(pts, 3, ctrlpts_size=n)
        curve.sample_size = 20001  # geomdl evaluates in Python: a coarser sampling, still << E_MAX
        return float(cKDTree(np.array(curve.evalpts)).query(points)[0].max())

    start = time.perf_counter()
    lo, hi = 4, points.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if error(mid) <= E_MAX:
            hi = mid
        else:
            lo = mid + 1
    search = time.perf_counter() - start
    return lo, error(lo), best_time(lambda: fit(lo), repeat=1), search


def ours(points: np.ndarray, **options):
    from nurbs_cnc.core.fitting import fit_toolpath

    kwargs = dict(degree=3, tol_position=E_MAX, tol_chord=None, **options)
    result = fit_toolpath(points, **kwargs)
    seconds = best_time(lambda: fit_toolpath(points, **kwargs))
    return result.report.control_points, max_error(points, result.tool_tip), seconds, result.ok


def part1() -> None:
    from nurbs_cnc.examples import spiral, toolpath1

    print("Part 1: control points and time at e_max = 0.02 mm (cubic; error = max distance to a dense sampling)")
    header = (f"  {'case':<10} {'fitter':<34} {'ctrl pts':>8} {'max err mm':>11} {'fit s':>8} {'search s':>9} "
              f"{'time ratio':>10}")
    print(header)
    for name, module, alpha in (("toolpath1", toolpath1, 1e-8), ("spiral", spiral, 0.0)):
        q = module.cl_data().positions
        rows = []
        n, e, t, ok = ours(q, gamma=1.0, beta=1e3, alpha=alpha)
        rows.append((f"nurbs_cnc (b=1e3, a={alpha:g})", n, e, t, None))
        n, e, t, ok = ours(q, gamma=1.0, beta=0.0, alpha=0.0)
        rows.append(("nurbs_cnc (least squares)", n, e, t, None))
        # The loop only adds control points; from the fewest it can hold, it shows its own count.
        n, e, t, ok = ours(q, gamma=1.0, beta=0.0, alpha=0.0, initial_control_points=4)
        rows.append(("nurbs_cnc (least squares, from 4)", n, e, t, None))
        reference = rows[0][3]
        for label, fn in (("scipy FITPACK splprep", lambda: fitpack(q, "splprep")),
                          ("scipy make_splprep", lambda: fitpack(q, "make_splprep")),
                          ("geomdl approximate_curve", lambda: geomdl_fit(q))):
            n, e, t, search = fn()
            rows.append((label, n, e, t, search))
        for label, n, e, t, search in rows:
            ratio = t / reference
            print(f"  {name:<10} {label:<34} {n:>8d} {e:>11.5f} {t:>8.4f} "
                  f"{'' if search is None else f'{search:.2f}':>9} {ratio:>10.2f}")
    print("  (time ratio: fit time / nurbs_cnc's thesis-weighted fit time)")


# -- part 2: files ------------------------------------------------------------------------------------
def _write_cases(directory: Path, quick: bool) -> list[tuple[str, Path, dict]]:
    from nurbs_cnc.examples import spiral, toolpath1
    from nurbs_cnc.io.cl_files import CLData, format_csv

    sizes = (300, 10_000) if quick else (300, 10_000, 100_000)
    cases = []
    for n in sizes:
        path = directory / f"toolpath1_{n}.csv"
        path.write_text(format_csv(toolpath1.cl_data(n)))
        cases.append((f"toolpath1, {n} pts", path, dict(toolpath1.FIT)))
    for n in sizes:
        u = np.linspace(0.0, 2 * np.pi * n / 50, n)
        path = directory / f"spiral_{n}.csv"
        path.write_text(format_csv(CLData(positions=spiral.tool_tip(u))))
        cases.append((f"spiral, {n} pts ({n // 50} turns)", path, dict(degree=5, beta=1e3, alpha=0.0,
                                                                        tol_position=E_MAX, tol_chord=None)))
    return cases


def child(path: str, options: str) -> None:
    """One fit in this process: print time, result and peak RSS as JSON."""
    start = time.perf_counter()
    from nurbs_cnc.core.fitting import fit_toolpath
    from nurbs_cnc.io.cl_files import read_cl

    imported = time.perf_counter()
    cl = read_cl(path)
    read = time.perf_counter()
    result = fit_toolpath(cl, **json.loads(options))
    done = time.perf_counter()
    r = result.report
    print(json.dumps({"import_s": imported - start, "read_s": read - imported, "fit_s": done - read,
                      "status": r.status, "control_points": r.control_points, "passes": len(r.history),
                      "max_error": r.max_error, "max_orientation_error": r.max_orientation_error,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))


def part2(quick: bool) -> None:
    print("\nPart 2: CL file -> fit, one fresh process per file (peak RSS includes numpy/scipy, ~90 MB)")
    print(f"  {'file':<30} {'read s':>7} {'fit s':>8} {'status':>10} {'ctrl pts':>8} {'passes':>6} "
          f"{'max err':>8} {'peak MB':>8} {'splprep s':>10} {'its ctrl':>8} {'ratio':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, path, options in _write_cases(Path(tmp), quick):
            out = subprocess.run([sys.executable, __file__, "--child", str(path), json.dumps(options)],
                                 capture_output=True, text=True, check=True, env=dict(os.environ))
            row = json.loads(out.stdout.strip().splitlines()[-1])
            from nurbs_cnc.io.cl_files import read_cl

            q = read_cl(path).positions
            peer = ""
            if q.shape[0] <= 10_000:
                n, e, t, _ = fitpack(q, "splprep")
                peer = f"{t:>10.3f} {n:>8d} {row['fit_s'] / t:>6.2f}"
                if e > E_MAX:
                    peer += f"  (splprep misses e_max: {e:.3f} mm)"
            print(f"  {label:<30} {row['read_s']:>7.3f} {row['fit_s']:>8.3f} {row['status']:>10} "
                  f"{row['control_points']:>8d} {row['passes']:>6d} {row['max_error']:>8.4f} "
                  f"{row['peak_rss_mb']:>8.0f} {peer}", flush=True)
    print("  targets: toolpath 1 (300 pts) < 1 s; 100k points < 60 s and < 2048 MB; ratio = our fit s / splprep fit s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 100k-point files")
    parser.add_argument("--child", nargs=2, metavar=("FILE", "OPTIONS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return
    print(f"numpy {np.__version__}, scipy {__import__('scipy').__version__}, "
          f"geomdl {__import__('geomdl').__version__}, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}")
    part1()
    part2(args.quick)


if __name__ == "__main__":
    main()
