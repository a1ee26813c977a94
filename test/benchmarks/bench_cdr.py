"""Cost of the fixed-layout CDR (nurbs_cnc.bag.cdr) per message, against rclpy's serializer and
rosbags' in the same run.

    python test/benchmarks/bench_cdr.py [--repeat 5]

Per message kind of the lockstep (joint_states of 5 axes, one axis' axis_effort, a tool pose, a
100-point axis_reference block): encode (values -> CDR bytes) and decode (match the layout,
stamp and values) in ns per message, best of ``--repeat``; the peers are rclpy's
serialize_message / deserialize_message of the same message (what a node without the layouts
pays, message object construction not counted) and rosbags' serialize_cdr. Then the batch decoder
of recorded runs against rclpy message by message.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from nurbs_cnc.ros import environment

AXES = ["x", "y", "z", "a", "c"]


def best_ns(fn, n: int, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        started = time.perf_counter_ns()
        for _ in range(n):
            fn()
        times.append((time.perf_counter_ns() - started) / n)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    claim = environment.claim_domain_id()
    environment.configure(domain_id=claim.domain_id)     # rclpy is imported below (no node is started)
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_typestore

    from nurbs_cnc.bag import cdr
    from nurbs_cnc.ros.bag_bridge import check_layout, message_class

    store = get_typestore(Stores.ROS2_JAZZY)
    rng = np.random.default_rng(0)
    q = rng.normal(size=(100, 5))
    joint = check_layout(cdr.JointStateLayout(AXES))
    effort = check_layout(cdr.JointStateLayout(["x"], (0, 0, 1)))
    pose = check_layout(cdr.PoseStampedLayout("workpiece"))
    block = check_layout(cdr.JointTrajectoryLayout(AXES, 100, 1_000_000))
    values5, pose7 = q[0].tolist(), q[1].tolist() + [0.5, 0.5]
    cases = {
        "joint_states (5 axes)": (joint, lambda: joint.encode(1, 2, values5, values5, values5),
                                  lambda raw: (joint.matches(raw), joint.stamp(raw), joint.values(raw, 0),
                                               joint.values(raw, 1))),
        "axis_effort (1 axis)": (effort, lambda: effort.encode(1, 2, effort=(0.5,)),
                                 lambda raw: (effort.matches(raw), effort.stamp(raw), effort.values(raw, 2))),
        "tool pose": (pose, lambda: pose.encode(1, 2, pose7),
                      lambda raw: (pose.matches(raw), pose.stamp(raw), pose.pose(raw))),
        "axis_reference (100 pts)": (block, lambda: block.encode(1, 2, q, q, q),
                                     lambda raw: (block.matches(raw), block.stamp(raw), block.decode(raw))),
    }
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.2f}; ns per message, best of {args.repeat}")
    print(f"{'message':26s} {'encode':>9s} {'rclpy ser':>10s} {'rosbags':>9s} {'ratio':>6s} | "
          f"{'decode':>8s} {'rclpy de':>9s} {'ratio':>6s}")
    for name, (layout, encode, decode) in cases.items():
        n = 200 if layout is block else 20000
        raw = encode()
        cls = message_class(layout.type_name)
        msg = deserialize_message(raw, cls)
        theirs = store.deserialize_cdr(raw, layout.type_name)
        t_enc = best_ns(encode, n, args.repeat)
        t_ser = best_ns(lambda: serialize_message(msg), n, args.repeat)
        t_rosbags = best_ns(lambda: store.serialize_cdr(theirs, layout.type_name), max(n // 10, 20), args.repeat)
        t_dec = best_ns(lambda: decode(raw), n, args.repeat)
        t_des = best_ns(lambda: deserialize_message(raw, cls), n, args.repeat)
        print(f"{name:26s} {t_enc:9.0f} {t_ser:10.0f} {t_rosbags:9.0f} {t_ser / t_enc:6.1f} | "
              f"{t_dec:8.0f} {t_des:9.0f} {t_des / t_dec:6.1f}")
    recorded = [joint.encode(k // 1000, (k % 1000) * 1_000_000, values5, values5, values5) for k in range(20000)]
    cls = message_class(joint.type_name)
    t_batch = best_ns(lambda: cdr.decode_joint_states(recorded), 1, args.repeat) / len(recorded)
    t_each = best_ns(lambda: [deserialize_message(r, cls) for r in recorded], 1, args.repeat) / len(recorded)
    print(f"batch decode of 20000 recorded joint_states: {t_batch:.0f} ns/msg; rclpy one by one {t_each:.0f} "
          f"ns/msg ({t_each / t_batch:.1f}x)")
    claim.release()


if __name__ == "__main__":
    main()
