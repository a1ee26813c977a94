"""Run report speed: bag -> arrays (extraction), metrics, figures, against named peers.

    .venv/bin/python test/benchmarks/bench_report.py [--samples N]

1. Extraction: the run's per-sample streams of a 5-axis contract bag (N samples, 10 messages per
   sample: tool_reference, axis_reference, 5 x axis_effort, joint_states, tool_state, /clock)
   into aligned arrays, by ``extract_run`` (batch CDR decoding), against two peers reading the
   same messages in the same run: rclpy's ``deserialize_message`` per message (the standard
   ROS 2 way, with our bag reader) and the independent ``rosbags`` AnyReader with its CDR
   deserializer. The peers only deserialize; building arrays would cost them more.
2. The report's stages on the same run: metrics, constraint curve, each figure.

Timing noise: this machine's 2 vCPUs are shared; run it twice.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analysis"))

from contract_bag import RunArrays, write_contract_bag  # noqa: E402


def synthetic_run(n: int) -> RunArrays:
    """A 5-axis motion (smooth, inside the strokes) with small tracking errors, n samples at 1 ms."""
    from nurbs_cnc.core.kinematics import kinematics_for
    from nurbs_cnc.core.machine import load_machine

    machine = load_machine("five_axis_trt")
    t = np.arange(n) * machine.sample_time
    w = 2 * np.pi / max(t[-1], 1e-3)
    ref = np.column_stack([20 * np.sin(w * t), 15 * np.cos(w * t) - 15, -10 * np.sin(0.5 * w * t),
                           -0.6 - 0.2 * np.sin(w * t), 0.5 * w * t])
    act = ref - 1e-3 * np.cos(3 * w * t)[:, None]
    v = np.gradient(ref, machine.sample_time, axis=0)
    kin = kinematics_for(machine)
    tip, axis = kin.forward(ref)
    tip_act, axis_act = kin.forward(act)
    measured = np.round(act / 1e-3) * 1e-3
    return RunArrays(machine.axis_names, machine.sample_time, ref, v, np.gradient(v, machine.sample_time, axis=0),
                     measured, np.gradient(measured, machine.sample_time, axis=0),
                     0.1 * np.sin(w * t)[:, None] * np.ones(5),
                     tip, axis, tip_act, axis_act,
                     run_states=[{"node": "drive_plant", "state": "done", "steps": n, "machine": machine.name}])


def timed(fn, repeat: int = 3):
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def peer_rclpy(bag: Path, topics: list[str]) -> int:
    from rclpy.serialization import deserialize_message

    from nurbs_cnc.analysis.extract import _message_class
    from nurbs_cnc.bag.reader import BagReader

    reader = BagReader(bag)
    classes = {name: _message_class(reader.topics[name].type) for name in topics}
    count = 0
    for message in reader.messages(topics=topics):
        deserialize_message(message.data, classes[message.topic])
        count += 1
    return count


def peer_rosbags(bag: Path, topics: list[str]) -> int:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    count = 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        connections = [c for c in reader.connections if c.topic in topics]
        for connection, _, raw in reader.messages(connections=connections):
            reader.deserialize(raw, connection.msgtype)
            count += 1
    return count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000, help="samples of the synthetic 5-axis run")
    args = parser.parse_args()
    from nurbs_cnc.analysis.extract import extract_run

    work = Path(tempfile.mkdtemp(prefix="bench_report_"))
    try:
        bag = work / "run"
        write_contract_bag(bag, synthetic_run(args.samples), roles=("tool_reference", "axis_reference", "joint_states",
                                                                    "axis_effort", "tool_state"))
        topics = [f"/cnc/{r}" for r in ("tool_reference", "axis_reference", "joint_states", "axis_effort",
                                        "tool_state")]
        size = sum(p.stat().st_size for p in bag.iterdir()) / 2**20
        extract_run(bag)                                       # imports, caches
        ours, data = timed(lambda: extract_run(bag))
        rclpy_s, count = timed(lambda: peer_rclpy(bag, topics))
        rosbags_s, count2 = timed(lambda: peer_rosbags(bag, topics))
        assert count == count2 and data.n_samples == args.samples
        print(f"1. extraction: 5-axis contract bag, {args.samples} samples, {count} run messages, {size:.1f} MiB")
        print(f"   {'':34s} {'time [s]':>9s} {'msgs/s':>10s} {'vs ours':>8s}")
        for name, seconds in (("extract_run (batch CDR -> arrays)", ours),
                              ("rclpy deserialize_message (peer)", rclpy_s),
                              ("rosbags AnyReader.deserialize (peer)", rosbags_s)):
            print(f"   {name:34s} {seconds:9.3f} {count / seconds:10.0f} {seconds / ours:7.1f}x")

        from nurbs_cnc.analysis import plots
        from nurbs_cnc.analysis.metrics import compute_metrics

        metrics_s, metrics = timed(lambda: compute_metrics(data))
        print(f"2. report stages on the same run ({args.samples} samples, 5 axes)")
        print(f"   metrics (errors, limits, events, cycle time)  {metrics_s:7.3f} s")
        plots.require_matplotlib()
        out = work / "figures"
        out.mkdir()
        for name in ("path", "axes", "errors"):
            seconds, _ = timed(lambda: getattr(plots, f"plot_{name}")(data, metrics, out / f"{name}.png"), repeat=1)
            print(f"   figure {name + '.png':38s} {seconds:7.3f} s")
        seconds, _ = timed(lambda: plots.plot_feed(data, metrics, None, out / "feed.png"), repeat=1)
        print(f"   figure {'feed.png (no constraint curve)':38s} {seconds:7.3f} s")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
