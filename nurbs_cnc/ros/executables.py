"""The package's ROS executables, declared once.

setup.py reads this file as it is (``runpy.run_path``: no rclpy, no package import) to write
the console scripts ``ros2 run nurbs_cnc <name>`` finds; the launcher (nurbs_cnc.ros.launch)
starts the graph's nodes from it, and the composed graph (nurbs_cnc.ros.compose) builds their
classes from it. Standard library only.
"""
from __future__ import annotations

from typing import NamedTuple

__all__ = ["EXECUTABLES", "GRAPH", "Executable", "by_name", "graph_node_names"]


class Executable(NamedTuple):
    """One executable: ``module:main`` runs ``node_class`` (None: not composable). With an
    ``axis_prefix`` a graph runs one node per machine axis, named ``<axis_prefix>_<axis>``."""

    name: str
    module: str
    node_class: str | None
    axis_prefix: str = ""

    @property
    def entry_point(self) -> str:
        return f"{self.module}:main"

    def node_names(self, axes=()) -> tuple[str, ...]:
        """The names of this executable's nodes in a graph on a machine with ``axes``."""
        return tuple(f"{self.axis_prefix}_{a}" for a in axes) if self.axis_prefix else (self.name,)


EXECUTABLES = (
    Executable("fitter", "nurbs_cnc.ros.nodes.fitter", "FitterNode"),
    Executable("feed_scheduler", "nurbs_cnc.ros.nodes.feed_scheduler", "FeedSchedulerNode"),
    Executable("interpolator", "nurbs_cnc.ros.nodes.interpolator", "InterpolatorNode"),
    Executable("inverse_kinematics", "nurbs_cnc.ros.nodes.inverse_kinematics", "InverseKinematicsNode"),
    Executable("servo_controller", "nurbs_cnc.ros.nodes.servo_controller", "ServoControllerNode",
               axis_prefix="servo"),
    Executable("drive_plant", "nurbs_cnc.ros.nodes.drive_plant", "DrivePlantNode"),
    Executable("bag_recorder", "nurbs_cnc.ros.nodes.bag_recorder", None),
)
# The nodes of a run, in start order: the plant last (it owns /clock and waits for the rest).
GRAPH = ("fitter", "feed_scheduler", "interpolator", "inverse_kinematics", "servo_controller", "drive_plant")


def graph_node_names(axes) -> tuple[str, ...]:
    """Every node name of a run on a machine with ``axes``, in start order."""
    return tuple(n for name in GRAPH for n in by_name(name).node_names(axes))


def by_name(name: str) -> Executable:
    for executable in EXECUTABLES:
        if executable.name == name:
            return executable
    raise KeyError(f"no executable {name!r}; executables: {', '.join(e.name for e in EXECUTABLES)}")
