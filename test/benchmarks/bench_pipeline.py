"""Cost of the offline closed-loop pipeline (nurbs-cnc simulate) per stage.

    python test/benchmarks/bench_pipeline.py [--program spiral_toolpath] [--repeat 3]

Times the preparation (FCP fit + feed schedule), the reference stage (FCP + spline evaluation in
aligned blocks), the IK stage (with the pose transport), the lockstep servo/plant loop and the
whole run, for the spiral (5 axes) and the fan (X-Y). Peer: the control core's batch loop
(closed_loop.simulate) on the same references and the same plant/controller objects; the
lockstep stages must cost about the same (they add the per-step bookkeeping the nodes need).
"""
from __future__ import annotations

import argparse
import time

from nurbs_cnc.core.control import build_axes, simulate
from nurbs_cnc.core.kinematics import kinematics_for
from nurbs_cnc.pipeline import AxisReferenceStage, ReferenceStage, prepare_program, run_offline, transport_poses
from nurbs_cnc.pipeline.inputs import load_toolpath
from nurbs_cnc.pipeline.params_file import run_config_from_params
from nurbs_cnc.resources import config_path

CASES = (("spiral_toolpath", "spiral_5axis.yaml"), ("fan_toolpath", "fan_xy.yaml"))


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - started)
    return min(times), value


def bench(program: str, params: str, repeat: int) -> None:
    config = run_config_from_params(config_path("params", params))
    toolpath = load_toolpath(program)
    t_prep, prepared = best(lambda: prepare_program(toolpath, config), repeat)
    machine = prepared.machine
    ref = ReferenceStage(prepared.toolpath, prepared.fcp, prepared.profile, machine.sample_time,
                         settle_time=config.settle_time)
    t_ref, blocks = best(lambda: [transport_poses(b) + (b.k0,) for b in ref.blocks()], repeat)

    def ik():
        stage = AxisReferenceStage(kinematics_for(machine), machine.sample_time, ref.n_samples, branch=config.branch)
        return [stage.push(k0, tips, axes) for tips, axes, k0 in blocks]

    t_ik, _ = best(ik, repeat)
    t_run, result = best(lambda: run_offline(prepared, config), repeat)
    lockstep = min(run_offline(prepared, config).metrics["lockstep_time_s"] for _ in range(repeat))
    axes = build_axes(machine, config.controller_spec())
    plants = {n: a.plant for n, a in axes.items()}
    controllers = {n: a.controller for n, a in axes.items()}
    s = result.series
    t_peer, _ = best(lambda: simulate(plants, controllers, s["axis_reference"], s["axis_reference_velocity"],
                                      s["axis_reference_acceleration"]), repeat)
    n = ref.n_samples
    print(f"{program} on {machine.name}: {n} samples ({prepared.profile.duration:.3f} s of motion + settle), "
          f"{len(machine.axis_names)} axes, {prepared.fcp.n_segments} FCP segments")
    print(f"  prepare (FCP fit + schedule)  {t_prep * 1e3:8.1f} ms")
    print(f"  reference stage               {t_ref * 1e3:8.1f} ms  {t_ref / n * 1e6:6.2f} us/sample")
    print(f"  IK stage                      {t_ik * 1e3:8.1f} ms  {t_ik / n * 1e6:6.2f} us/sample")
    print(f"  lockstep servo/plant stages   {lockstep * 1e3:8.1f} ms  {lockstep / n * 1e6:6.2f} us/step")
    print(f"  peer closed_loop.simulate     {t_peer * 1e3:8.1f} ms  {t_peer / n * 1e6:6.2f} us/step  "
          f"(lockstep / peer = {lockstep / t_peer:.2f}x)")
    print(f"  whole run_offline             {t_run * 1e3:8.1f} ms  (real-time factor {n * machine.sample_time / t_run:.1f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    for program, params in CASES:
        bench(program, params, args.repeat)


if __name__ == "__main__":
    main()
