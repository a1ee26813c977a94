"""Test helper process: publishes a known message stream and says what it published.

    publisher.py OUT.json --topics /a /b --count N --period S [--latched /l] [--best-effort]

Publishes a std_msgs/String on ``--latched`` (reliable, transient_local) at once; waits until
every stream topic has a subscriber; then publishes ``count`` sensor_msgs/JointState messages
round robin over ``--topics``, one every ``period`` seconds (message k: stamp k ns, positions
[k] * 5, velocities [0.5] * 5, joints x y z a c); waits for the acknowledgements and writes
{topic: [k of each message, in order]} (the latched topic: [its string]) to OUT.json. Contents,
not serialize_message's bytes: rclpy leaves their alignment padding uninitialized. Then it lingers until
SIGINT/SIGTERM (so that a latched message stays available).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import threading
import time

from nurbs_cnc.ros import environment

parser = argparse.ArgumentParser()
parser.add_argument("out")
parser.add_argument("--topics", nargs="+", default=[])
parser.add_argument("--count", type=int, default=0)
parser.add_argument("--period", type=float, default=0.001)
parser.add_argument("--latched", default=None)
parser.add_argument("--best-effort", action="store_true")
parser.add_argument("--progress", default=None, help="file that gets the number published so far")
parser.add_argument("--ack-timeout", type=float, default=10.0)
args = parser.parse_args()

rclpy = environment.init(args=[])
stop = threading.Event()
for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, lambda *_: stop.set())
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

node = rclpy.create_node("test_stream_publisher")
published = {}
if args.latched:
    latched_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
    latched = node.create_publisher(String, args.latched, latched_qos)
    message = String(data="toolpath document v1")
    latched.publish(message)
    published[args.latched] = [message.data]
qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT if args.best_effort
                 else ReliabilityPolicy.RELIABLE)
publishers = [node.create_publisher(JointState, t, qos) for t in args.topics]
for t in args.topics:
    published[t] = []
deadline = time.monotonic() + 60
while publishers and any(p.get_subscription_count() == 0 for p in publishers):
    if stop.is_set() or time.monotonic() > deadline:
        raise SystemExit("no subscriber appeared")
    time.sleep(0.02)
time.sleep(0.3)  # let every topic's subscription match, not just the first
start = time.perf_counter()
for k in range(args.count):
    if stop.is_set():
        break
    index = k % len(publishers)
    message = JointState(name=["x", "y", "z", "a", "c"], position=[float(k)] * 5, velocity=[0.5] * 5)
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(k, 1000)
    publishers[index].publish(message)
    published[args.topics[index]].append(k)
    if args.progress and k % 100 == 0:
        with open(args.progress + ".tmp", "w") as f:
            f.write(str(k + 1))
        os.replace(args.progress + ".tmp", args.progress)
    target = start + (k + 1) * args.period
    while time.perf_counter() < target:
        pass
for p in publishers:
    p.wait_for_all_acked(Duration(seconds=args.ack_timeout))
with open(args.out + ".tmp", "w") as f:
    json.dump(published, f)
os.replace(args.out + ".tmp", args.out)
while not stop.is_set():
    stop.wait(0.1)
node.destroy_node()
rclpy.try_shutdown()
