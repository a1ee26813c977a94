"""Real-time factor of the full 5-axis graph (spiral, Ts = 1 ms) on this machine.

    python test/benchmarks/bench_graph.py [--repeat N] [--program spiral_toolpath] [--executors events,single]

Runs the node graph as separate processes and composed in one process, with rclpy's
EventsExecutor (the project default) and the SingleThreadedExecutor, and the offline pipeline
(the same stages without ROS) as the peer. Prints steps/s, the real-time factor (simulated s
per wall s) and the ratios. Targets (issue 7): RTF >= 1.0 separate, >= 3.0 in one process.
"""
from __future__ import annotations

import argparse
import os
import tempfile

from nurbs_cnc.resources import config_path
from nurbs_cnc.ros import environment


def offline_steps_per_s(program: str, params: str) -> float:
    from nurbs_cnc.pipeline import prepare_program, run_offline
    from nurbs_cnc.pipeline.inputs import load_toolpath
    from nurbs_cnc.pipeline.params_file import run_config_from_params

    config = run_config_from_params(params)
    prepared = prepare_program(load_toolpath(program), config)
    result = run_offline(prepared, config)
    return result.series["time"].size / result.metrics["lockstep_time_s"]


def graph_run(program: str, params: str, single: bool, executor: str) -> dict:
    from nurbs_cnc.ros.launch.run import RunRequest, run_graph

    with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
        outcome = run_graph(RunRequest(program=program, params_file=params, single_process=single,
                                       parameters={"executor": executor}, log_dir=tmp))
    if outcome.status != "done":
        raise SystemExit(f"run failed: {outcome.summary()}")
    return outcome.plant


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--program", default="spiral_toolpath")
    parser.add_argument("--params", default=str(config_path("params", "spiral_5axis.yaml")))
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--executors", default="events,single")
    args = parser.parse_args()
    claim = None
    if not os.environ.get("ROS_DOMAIN_ID"):
        claim = environment.claim_domain_id()
        os.environ["ROS_DOMAIN_ID"] = str(claim.domain_id)
    environment.configure()
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.2f}; program {args.program}")
    peer = max(offline_steps_per_s(args.program, args.params) for _ in range(args.repeat))
    print(f"offline lockstep (same servo/plant stages, no ROS): {peer:9.0f} steps/s  (RTF {peer / 1000:.2f})")
    for single in (False, True):
        for executor in args.executors.split(","):
            runs = [graph_run(args.program, args.params, single, executor) for _ in range(args.repeat)]
            best = max(runs, key=lambda r: r["rtf"])
            mode = "single process " if single else "separate procs "
            each = ", ".join(f"{r['rtf']:.3f}" for r in runs)
            print(f"graph, {mode} {executor:6s}: {best['steps_per_s']:9.0f} steps/s  RTF {best['rtf']:.3f} "
                  f"(runs: {each}; re-sends {best['resends']}); "
                  f"offline / graph = {peer / best['steps_per_s']:.1f}x")
    if claim is not None:
        claim.release()


if __name__ == "__main__":
    main()
