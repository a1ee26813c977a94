"""Executor choice and the spin loop every nurbs_cnc executable uses.

``executor`` (a parameter of every node) is ``auto`` by default, which is rclpy's
EventsExecutor (``rclpy.experimental``, driven by ``spin_once(timeout)``: its ``spin()`` never
delivered a message from another process here), in a node's own process and in the composed
graph alike; ``single`` is rclpy's SingleThreadedExecutor (~430 lockstep steps/s across
processes). The middleware tells the EventsExecutor of each message, where a wait-set executor
attaches and detaches every entity's condition on each wait.

A custom executor on one static rcl wait set (draining every ready subscription per wake-up)
was kept for the composed graph while it measured faster there. Measured again with
test/benchmarks/bench_graph.py's configurations, runs interleaved on the shared 2 vCPUs (load
6-14 from other work), real-time factor of the 5-axis spiral at Ts = 1 ms:

=====================  ========  =========  ===========================================
graph                  executor  best of 8  runs (interleaved with the other executor)
=====================  ========  =========  ===========================================
one process            events    1.80       1.60 0.85 0.76 1.41 1.27 1.19 0.49 1.80
one process            waitset   1.31       1.27 0.51 0.78 0.95 1.08 0.51 0.66 1.31
separate processes     events    0.80       0.61 0.80 0.26 0.45 0.56 0.57 0.51 0.48
separate processes     waitset   0.82       0.44 0.49 0.44 0.36 0.82 0.28 0.36 0.71
=====================  ========  =========  ===========================================

In one process the EventsExecutor was faster in 6 of the 8 pairs (the other two by 0.02 and
0.17), and in 2 of 3 of an earlier run at load 6-9 (3.13 vs 2.70 the exception); across
processes it was already the default. So the wait-set executor, and the private rclpy API it
needed, are gone; the recorder's receive loop is the one user of rclpy internals left
(nurbs_cnc.ros.rclpy_private).

:func:`spin` ends on SIGINT/SIGTERM without shutting rclpy down first, so that the nodes can
hand their last samples to a recorder (:func:`flush_streams`) before they exit.
"""
from __future__ import annotations

import time
from typing import Callable, Iterable

from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from nurbs_cnc.ros.nodes.parameters import EXECUTOR
from nurbs_cnc.ros.signals import StopOnSignal

EXECUTORS = EXECUTOR.choices            # the nodes' `executor` parameter (one declaration)
DEFAULT_EXECUTOR = EXECUTOR.default


def resolve(kind: str) -> str:
    """The executor ``auto`` stands for (events, however many nodes share the process)."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")
    return "events" if kind == "auto" else kind


def make_executor(kind: str = "events", context=None):
    kind = resolve(kind)
    return EventsExecutor(context=context) if kind == "events" else SingleThreadedExecutor(context=context)


def flush_streams(nodes: Iterable, timeout: float = 4.0) -> list[str]:
    """Wait (up to ``timeout`` s in all) until every sample of the nodes' stream publishers is
    acknowledged, for the streams a transient-local subscriber (a recorder) reads; returns the
    topics that timed out.

    A sample a recorder lost on a loaded machine (a full shared-memory queue) is repaired from
    the writer's history when the writer next sends a heartbeat; a writer that exits before
    then leaves a hole in the bag. The wait lasts until that heartbeat (Fast DDS's default
    period is 3 s; a shorter one in the DDS profile shortens it). Streams nobody records are
    not waited for: the lockstep nodes subscribe volatile and are stopping too.
    """
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy

    deadline = time.monotonic() + timeout
    late = []
    for node in nodes:
        for pub in node.publishers:
            profile = pub.qos_profile
            if profile.durability != DurabilityPolicy.TRANSIENT_LOCAL or profile.depth <= 1:
                continue                       # a latched document: nothing accumulates
            try:
                readers = node.get_subscriptions_info_by_topic(pub.topic_name)
                if not any(r.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for r in readers):
                    continue
                left = max(0.0, deadline - time.monotonic())
                if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                    late.append(pub.topic_name)
            except Exception:  # noqa: BLE001 - a context already shut down: nothing left to hand over
                return late
    return late


def spin(nodes: Iterable, kind: str = DEFAULT_EXECUTOR, until: Callable[[], bool] | None = None,
         period: float = 0.1, flush_timeout: float = 4.0) -> None:
    """Spin ``nodes`` on one executor until ``until()`` is true, SIGINT/SIGTERM or rclpy shuts
    down; then :func:`flush_streams`, destroy the nodes and shut rclpy down."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    nodes = list(nodes)
    executor = make_executor(kind)
    stop = StopOnSignal()              # after the executor: the EventsExecutor installs handlers of its own
    for node in nodes:
        executor.add_node(node)
    try:
        while not stop.requested and rclpy.ok() and not (until and until()):
            executor.spin_once(timeout_sec=period)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.restore()
        if rclpy.ok():
            late = flush_streams(nodes, flush_timeout)
            if late:
                nodes[0].get_logger().warning(f"a recorder may lack the last samples of {', '.join(late)}")
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        if rclpy.ok():
            rclpy.shutdown()
