"""Test helper process: receives serialized messages and writes what arrived when.

    subscriber.py OUT.json --topics /a=pkg/msg/Type ... --count N [--timeout S] [--pause-script]

Subscribes (raw, reliable, volatile, depth 10000) to ``--topics``; stops after ``count``
messages or ``timeout`` seconds; writes {"messages": [[topic, hex data, DDS reception time
ns, source (publish) time ns], ...]} in arrival order to OUT.json. With ``--pause-script`` it drives /bag_player's pause
service (the player is started paused): 0.5 s after the service appears it notes how many
messages arrived (should be none), resumes; after ``--pause-after`` messages it pauses for
1 s and resumes; the wall times of those calls are written as well.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import time

from nurbs_cnc.ros import environment

parser = argparse.ArgumentParser()
parser.add_argument("out")
parser.add_argument("--topics", nargs="+", required=True)
parser.add_argument("--count", type=int, required=True)
parser.add_argument("--timeout", type=float, default=60.0)
parser.add_argument("--pause-script", action="store_true")
parser.add_argument("--pause-after", type=int, default=40)
parser.add_argument("--count-topic", default=None, help="count only this topic's messages")
args = parser.parse_args()

rclpy = environment.init(args=[])
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

node = rclpy.create_node("test_bag_subscriber")
received = []


def on_message(topic):
    def callback(data, info):
        received.append([topic, bytes(data).hex(), info["received_timestamp"], info["source_timestamp"]])
    return callback


qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
for item in args.topics:
    topic, type_name = item.split("=")
    package, _, name = type_name.split("/")
    cls = getattr(importlib.import_module(f"{package}.msg"), name)
    node.create_subscription(cls, topic, on_message(topic), qos, raw=True)
executor = rclpy.executors.SingleThreadedExecutor()
executor.add_node(node)
report = {}


def spin_for(seconds, until=None):
    end = time.monotonic() + seconds
    while time.monotonic() < end and (until is None or not until()):
        executor.spin_once(timeout_sec=0.01)


def call(client, request):
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=10)
    return future.result()


deadline = time.monotonic() + args.timeout
if args.pause_script:
    from std_srvs.srv import SetBool

    client = node.create_client(SetBool, "/bag_player/set_paused")
    if not client.wait_for_service(timeout_sec=30):
        raise SystemExit("no /bag_player/set_paused service")
    spin_for(0.5)
    report["received_while_started_paused"] = len(received)
    report["resumed_1"] = time.time_ns()
    report["resume_1_reply"] = call(client, SetBool.Request(data=False)).message
    spin_for(deadline - time.monotonic(), until=lambda: len(received) >= args.pause_after)
    report["pause_reply"] = call(client, SetBool.Request(data=True)).message
    report["paused"] = time.time_ns()
    spin_for(1.0)
    report["received_at_resume"] = len(received)
    report["resumed_2"] = time.time_ns()
    report["resume_2_reply"] = call(client, SetBool.Request(data=False)).message
def enough():
    if args.count_topic is None:
        return len(received) >= args.count
    return sum(1 for r in received if r[0] == args.count_topic) >= args.count


spin_for(max(deadline - time.monotonic(), 0), until=enough)
report["messages"] = received
with open(args.out + ".tmp", "w") as f:
    json.dump(report, f)
os.replace(args.out + ".tmp", args.out)
node.destroy_node()
rclpy.try_shutdown()
