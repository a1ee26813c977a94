"""Executor choice and the spin loop every nurbs_cnc executable uses.

Neither of rclpy's executors suits both ways the graph runs, so ``executor`` (a parameter of
every node) is ``auto`` by default: the EventsExecutor for a process holding one node, the
wait-set executor (:class:`nurbs_cnc.ros.rclpy_private.WaitSetExecutor`) for the composed graph. Measured with the 5-axis spiral at Ts = 1 ms
(interleaved runs of test/benchmarks/bench_graph.py's configurations, medians, 2 shared vCPUs):

=====================  ========  ================  ==================  ==========
graph                  executor  real-time factor  servo CPU per step  runs, load
=====================  ========  ================  ==================  ==========
separate processes     events    1.38              127 us              3, ~4
separate processes     waitset   1.18              163 us              3, ~4
one process            waitset   6.0               -                   5, ~2.7
one process            events    5.7               -                   5, ~2.7
=====================  ========  ================  ==================  ==========

* Across processes every sample wakes its subscriber's thread, and rmw_fastrtps attaches and
  detaches every entity's condition on each wait; the EventsExecutor (``rclpy.experimental``,
  driven by ``spin_once(timeout)`` - its ``spin()`` never delivered a message from another
  process here) is told of each message by the middleware instead.
* In one process a publish lands in the subscriber's history at once; the wait-set executor
  takes everything ready per wait, where the EventsExecutor queues and dispatches one event
  per message.
* ``single`` is rclpy's SingleThreadedExecutor (~430 lockstep steps/s across processes).

:func:`spin` ends on SIGINT/SIGTERM without shutting rclpy down first, so that the nodes can
hand their last samples to a recorder (:func:`flush_streams`) before they exit.
"""
from __future__ import annotations

import time
from typing import Callable, Iterable

from nurbs_cnc.ros import rclpy_private
from nurbs_cnc.ros.signals import StopOnSignal

EXECUTORS = ("auto", "waitset", "events", "single")
DEFAULT_EXECUTOR = "auto"


def resolve(kind: str, n_nodes: int) -> str:
    """The executor ``auto`` stands for: events for one node per process, waitset for several."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")
    if kind == "auto":
        return "events" if n_nodes == 1 else "waitset"
    return kind


def make_executor(kind: str = "waitset", context=None):
    """The executor ``kind`` names; ``waitset`` falls back to the EventsExecutor where the private
    API it needs is not there (another rclpy: :func:`nurbs_cnc.ros.rclpy_private.usable` warns)."""
    if kind == "waitset" and rclpy_private.usable():
        return rclpy_private.WaitSetExecutor(context=context)
    if kind in ("waitset", "events"):
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")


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
    executor = make_executor(resolve(kind, len(nodes)))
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
