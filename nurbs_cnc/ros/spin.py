"""Executor choice and the spin loop every nurbs_cnc executable uses.

Measured here (plant + 5 servos in lockstep, separate processes, 2 cores): rclpy's
SingleThreadedExecutor ~430 steps/s; ``rclpy.experimental.EventsExecutor`` driven by
``spin_once(timeout)`` ~1000-1150 steps/s. ``EventsExecutor.spin()`` itself never delivered a
message from another process in the same trial, so the loop below always calls ``spin_once`` -
which also lets Python's signal handlers run between iterations (SIGINT/SIGTERM end the loop).
"""
from __future__ import annotations

from typing import Callable, Iterable

EXECUTORS = ("events", "single")


def make_executor(kind: str = "events", context=None):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")


def spin(nodes: Iterable, kind: str = "events", until: Callable[[], bool] | None = None,
         period: float = 0.1) -> None:
    """Spin ``nodes`` on one executor until ``until()`` is true or rclpy shuts down
    (SIGINT/SIGTERM); always destroys the nodes and shuts rclpy down."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    nodes = list(nodes)
    executor = make_executor(kind)
    for node in nodes:
        executor.add_node(node)
    try:
        while rclpy.ok() and not (until and until()):
            executor.spin_once(timeout_sec=period)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        if rclpy.ok():
            rclpy.shutdown()
