"""Program benchmark: per corpus program, blocks, segments and read + segment + FCP time, against
named peers measured in the same run; then the cycle table: our cycle time with exact stops and
its largest deviation from the programmed geometry, against the naive constant-feed cycle and
LinuxCNC 2.9's planner.

    .venv/bin/python test/benchmarks/bench_program.py            # the whole corpus
    .venv/bin/python test/benchmarks/bench_program.py ballnose_finish.nc
    .venv/bin/python test/benchmarks/bench_program.py --no-linuxcnc plate_pockets.ngc

Peers:
  * reading: a bare regex word scan of the same file (``re.findall`` of letter + number words,
    no modal state, no geometry): the floor of any Python G-code / APT reader;
  * fitting: scipy FITPACK ``splprep`` on the tool tips of each fitted run at the same
    smoothing target (s = points x (e_max / 2)^2, one call, no tolerance search), timed over
    the same runs our segmenter fitted.
Target: the 20,000-block program read and segmented well under 60 s.

Cycle table (the run's defaults: five_axis_trt, its slowest drive's velocity and half its acceleration and jerk):
  * ours: the program feed schedule with a stop at every corner (core.feed.program_schedule), the
    reference interpolated at 1 ms (ProgramReferenceStage, as simulate runs it); its deviation is
    the largest distance of those samples from LinuxCNC's own reading of the program (rs274:
    lines exact, arcs to 1e-4 mm), or "-" without LinuxCNC or for APT;
  * naive: every segment at its programmed feed (rapids at the machine's rapid speed) with
    infinite acceleration and a stop at each junction: sum(length / feed), on the path exactly;
  * LinuxCNC 2.9 (``peers.linuxcnc``): its planner on the same G-code at G61 (exact path, stops at
    corners) with the same path speed, 1000 mm/s^2 on every axis and the machine's axis
    velocities; no jerk limit. It runs in real time: the whole corpus takes ~10 minutes.
    3-axis G-code only (it reads no APT, and runs A/C words in joint space).
A blending column joins once corner blending (branch blend) is on main.
"""
from __future__ import annotations

import re
import sys
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import splprep

from nurbs_cnc.core.feed.program_schedule import schedule_program
from nurbs_cnc.core.fitting import FitOptions
from nurbs_cnc.core.machine import load_machine
from nurbs_cnc.core.program import segment_program
from nurbs_cnc.io.programs import read_program, read_text
from nurbs_cnc.pipeline import RunConfig, prepare_part_program
from nurbs_cnc.pipeline.inputs import load_run_input
from nurbs_cnc.pipeline.offline import reference_stage
from nurbs_cnc.pipeline.part_program import attach_segment_fcps
from nurbs_cnc.pipeline.program import feed_limits
from peers.deviation import polyline_distance as peer_distance
from peers.linuxcnc import AxisLimits, LinuxCncLimits, find_linuxcnc, programmed_path, run_linuxcnc

CONFIG = RunConfig()

DATA = Path(__file__).resolve().parents[1] / "data" / "programs"
_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")


def regex_scan(path: Path) -> float:
    """Seconds to split the file into letter + number words (the reading peer)."""
    t = time.perf_counter()
    text = read_text(path)
    count = sum(len(_WORD.findall(line)) for line in text.splitlines())
    assert count > 0
    return time.perf_counter() - t


def fitpack_runs(program, blocks) -> tuple[float, int]:
    """Seconds FITPACK takes on the tool tips of the fitted runs, and its coefficient count."""
    by_line = {b.line: b for b in blocks.blocks}
    total, coefficients = 0.0, 0
    e_max = FitOptions().tol_position
    for segment in program.segments:
        if segment.kind != "fitted":
            continue
        run = [by_line[n] for n in segment.source_lines if n in by_line]
        P = np.array([run[0].start] + [b.end for b in run])
        t = time.perf_counter()
        tck, _ = splprep(P.T, s=P.shape[0] * (e_max / 2) ** 2, k=3)
        total += time.perf_counter() - t
        coefficients += len(tck[1][0])
    return total, coefficients


def bench(path: Path) -> dict:
    t0 = time.perf_counter()
    blocks = read_program(path)
    t1 = time.perf_counter()
    result = segment_program(blocks)
    t2 = time.perf_counter()
    attach_segment_fcps(result.program, 1e-12)
    t3 = time.perf_counter()
    ours_fit = sum(s.spline.tool_tip.n_control_points for s in result.program.segments if s.kind == "fitted")
    peer_fit_s, peer_coefficients = fitpack_runs(result.program, blocks)
    return {"name": path.name, "blocks": len(blocks), "segments": len(result.program), "counts": result.counts,
            "status": result.status, "read": t1 - t0, "segment": t2 - t1, "fcp": t3 - t2,
            "peer_read": regex_scan(path), "control_points": ours_fit, "peer_fit": peer_fit_s,
            "peer_coefficients": peer_coefficients}


def naive_cycle(program, machine) -> float:
    """Seconds at the programmed feeds with infinite acceleration (the naive peer)."""
    rapid = float(np.sqrt(sum(a.rapid**2 for a in machine.axes if a.unit == "mm")))
    v_max = feed_limits(machine, CONFIG).V_max
    total = 0.0
    for segment in program.segments:
        feed = rapid if segment.motion == "rapid" else min(segment.feed or v_max, v_max)
        total += segment.length / feed
    return total


def linuxcnc_limits(machine) -> LinuxCncLimits:
    """The same path speed and tangential acceleration as ours, the machine's axis velocities."""
    limits = feed_limits(machine, CONFIG)
    axes = {a.name: AxisLimits(a.velocity, limits.A_max) for a in machine.axes if a.unit == "mm"}
    return LinuxCncLimits(axes, limits.V_max, limits.A_max)


def cycle_row(path: Path, machine, linuxcnc: bool) -> dict:
    t0 = time.perf_counter()
    document = load_run_input(str(path), machine=machine.name)
    t1 = time.perf_counter()
    result = schedule_program(document.program, machine, feed_limits(machine, CONFIG), profile=CONFIG.profile,
                              branch=CONFIG.branch)
    t2 = time.perf_counter()
    row = {"name": path.name, "blocks_segments": len(document.program), "build_s": t1 - t0, "schedule_s": t2 - t1,
           "ours": result.duration, "naive": naive_cycle(document.program, machine), "ours_dev": None,
           "cnc": None, "cnc_dev": None, "cnc_note": ""}
    five_axis = any(seg.spline.has_orientation for seg in document.program.segments)
    gcode = path.suffix.lower() in (".nc", ".ngc", ".tap") and not five_axis
    if not (linuxcnc and gcode):
        row["cnc_note"] = "n/a (APT or A/C)" if linuxcnc else "not run"
        return row
    programmed = programmed_path(path, 0.0).polyline()
    run = prepare_part_program(document, CONFIG)
    tips = np.vstack([block.position for block in reference_stage(run, CONFIG).blocks()])
    row["ours_dev"] = float(peer_distance(tips, programmed).max())
    peer = run_linuxcnc(path, linuxcnc_limits(machine), tolerance=0.0, timeout=1200)
    if peer.ok:
        row["cnc"], row["cnc_dev"] = peer.cycle_time, peer.deviation(programmed).max
    else:
        row["cnc_note"] = f"{peer.status.value}: {peer.message[:60]}"
    return row


def cycle_table(names, linuxcnc: bool) -> None:
    machine = load_machine(CONFIG.machine)
    limits = feed_limits(machine, CONFIG)
    print(f"\ncycle on {machine.name}, V {limits.V_max:g} mm/s, A {limits.A_max:g} mm/s^2, J {limits.J_max:g} mm/s^3, "
          "exact stops at corners")
    print(f"{'program':<22} {'segs':>5} {'build s':>8} {'sched s':>8} {'ours s':>8} {'naive s':>8} {'ours/naive':>10} "
          f"{'LinuxCNC s':>10} {'ours/CNC':>8}  {'dev ours mm':>11} {'dev CNC mm':>10}")
    for name in names:
        r = cycle_row(DATA / name, machine, linuxcnc)
        cnc = f"{r['cnc']:10.3f} {r['ours'] / r['cnc']:8.3f}" if r["cnc"] else f"{'-':>10} {'-':>8}"
        dev = lambda x: f"{x:.2e}" if x is not None else "-"  # noqa: E731
        print(f"{r['name']:<22} {r['blocks_segments']:>5} {r['build_s']:>8.2f} {r['schedule_s']:>8.2f} "
              f"{r['ours']:>8.3f} {r['naive']:>8.3f} {r['ours'] / r['naive']:>10.3f} {cnc}  {dev(r['ours_dev']):>11} "
              f"{dev(r['cnc_dev']):>10}  {r['cnc_note']}", flush=True)


def main(argv: list[str]) -> int:
    linuxcnc = "--no-linuxcnc" not in argv
    argv = [a for a in argv if a != "--no-linuxcnc"]
    if linuxcnc and find_linuxcnc() is None:
        print("LinuxCNC 2.9 is not installed (`make peers`): its column is skipped")
        linuxcnc = False
    names = argv or sorted(p.name for p in DATA.iterdir() if p.suffix != ".py")
    print(f"{'program':<22} {'blocks':>7} {'segs':>5} {'fit':>4} {'stops':>5} {'read s':>7} {'regex s':>7} {'x':>5} "
          f"{'segment s':>9} {'fcp s':>6} {'total s':>7}  {'ctrl':>5} {'FITPACK s':>9} {'coef':>5}  status")
    worst = 0.0
    for name in names:
        r = bench(DATA / name)
        total = r["read"] + r["segment"] + r["fcp"]
        ratio = r["read"] / max(r["peer_read"], 1e-9)
        print(f"{r['name']:<22} {r['blocks']:>7} {r['segments']:>5} {r['counts']['fitted']:>4} "
              f"{r['counts']['stops']:>5} {r['read']:>7.3f} {r['peer_read']:>7.3f} {ratio:>5.1f} {r['segment']:>9.3f} "
              f"{r['fcp']:>6.3f} {total:>7.2f}  {r['control_points']:>5} {r['peer_fit']:>9.3f} "
              f"{r['peer_coefficients']:>5}  {r['status']}")
        if r["blocks"] >= 20000:
            worst = max(worst, r["read"] + r["segment"])
    if worst:
        print(f"20,000+ block program read + segment: {worst:.2f} s (target: well under 60 s)")
    cycle_table(names, linuxcnc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
