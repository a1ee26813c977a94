"""The whole node graph in one process, on one executor (``nurbs-cnc run --single-process``).

    python -m nurbs_cnc.ros.compose --axes x,y,z,a,c [--set drive_plant.realtime=true ...] \\
        --ros-args -r __ns:=/cnc --params-file run.yaml -p machine:=five_axis_trt

The nodes are the same classes as the separate executables; ROS arguments apply to all of them
(a params file's node sections still select by node name), ``--set node.param=value`` to one.
"""
from __future__ import annotations

import argparse
import sys

import yaml


def build_nodes(axes, settings: dict[str, dict]):
    from rclpy.parameter import Parameter

    from nurbs_cnc.ros.nodes.drive_plant import DrivePlant
    from nurbs_cnc.ros.nodes.feed_scheduler import FeedScheduler
    from nurbs_cnc.ros.nodes.fitter import Fitter
    from nurbs_cnc.ros.nodes.interpolator import Interpolator
    from nurbs_cnc.ros.nodes.inverse_kinematics import InverseKinematics
    from nurbs_cnc.ros.nodes.servo_controller import ServoController

    def overrides(node: str, extra=None):
        values = {**settings.get(node, {}), **(extra or {})}
        return [Parameter(k, value=v) for k, v in values.items()]

    nodes = [Fitter(parameter_overrides=overrides("fitter")),
             FeedScheduler(parameter_overrides=overrides("feed_scheduler")),
             Interpolator(parameter_overrides=overrides("interpolator")),
             InverseKinematics(parameter_overrides=overrides("inverse_kinematics"))]
    for axis in axes:
        name = f"servo_{axis}"
        nodes.append(ServoController(name, parameter_overrides=overrides(name, {"axis": axis})))
    nodes.append(DrivePlant(parameter_overrides=overrides("drive_plant")))
    return nodes


def parse_settings(items) -> dict[str, dict]:
    settings: dict[str, dict] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        node, dot, name = key.partition(".")
        if not sep or not dot:
            raise SystemExit(f"compose: --set takes node.param=value, got {item!r}")
        settings.setdefault(node, {})[name] = yaml.safe_load(value) if value != "''" else ""
    return settings


def main(argv=None) -> int:
    from nurbs_cnc.ros import environment
    from nurbs_cnc.ros.spin import resolve, spin

    argv = list(sys.argv if argv is None else argv)
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    parser = argparse.ArgumentParser(prog="nurbs_cnc.ros.compose", description=__doc__)
    parser.add_argument("--axes", required=True, help="comma-separated machine axes (one servo each)")
    parser.add_argument("--set", action="append", default=[], help="node.param=value for one node")
    args = parser.parse_args(argv[1:split])
    settings = parse_settings(args.set)
    environment.init(args=argv)
    nodes = build_nodes([a for a in args.axes.split(",") if a], settings)
    kind = resolve(nodes[-1].get_parameter("executor").value)   # the plant's `executor` parameter
    nodes[-1].get_logger().info(f"{len(nodes)} nodes, spinning ({kind} executor)")   # warms rclpy's logger
    spin(nodes, kind=kind)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
