"""A ROS participant for the DDS tests, run as a separate process.

    python participant_probe.py NAME EXPECTED_COUNT TIMEOUT_S

Creates node NAME and publishes its name on ``roll_call`` every 50 ms. With EXPECTED_COUNT > 0 it
prints one JSON line (names heard, nodes in the graph) once it has heard EXPECTED_COUNT distinct
names (itself included) and sees as many nodes, or when TIMEOUT_S expires; with 0 it prints
``READY`` at once. Either way it then stays up, still publishing, until its stdin closes: a probe
that left early would vanish from the graph of the slower ones.
"""
from __future__ import annotations

import json
import select
import sys
import time

from nurbs_cnc.ros import environment


def main() -> int:
    name, expected, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    rclpy = environment.init()
    from std_msgs.msg import String

    node = rclpy.create_node(name)
    heard: set[str] = {name}
    node.create_subscription(String, "roll_call", lambda m: heard.add(m.data), 100)
    publisher = node.create_publisher(String, "roll_call", 100)
    message = String(data=name)
    deadline = time.monotonic() + timeout
    reported = expected == 0
    if reported:
        print("READY", flush=True)
    next_send = 0.0
    try:
        while True:
            now = time.monotonic()
            if now >= next_send:
                publisher.publish(message)
                next_send = now + 0.05
            rclpy.spin_once(node, timeout_sec=0.01)
            if not reported:
                nodes = node.get_node_names()
                if (len(heard) >= expected and len(nodes) >= expected) or now > deadline:
                    print(json.dumps({"name": name, "heard": sorted(heard), "nodes": sorted(nodes)}),
                          flush=True)
                    reported = True
            if select.select([sys.stdin], [], [], 0)[0] and not sys.stdin.readline():
                break  # the test closed our stdin
            if now > deadline + 60.0:
                break  # orphaned: never outlive the test by much
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
