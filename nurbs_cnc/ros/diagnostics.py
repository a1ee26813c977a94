"""``/diagnostics`` publishing: one DiagnosticStatus per event, named ``<node>: <topic>``."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from nurbs_cnc.ros.qos import DIAGNOSTICS

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


class Diagnostics:
    """Publishes to the global ``/diagnostics`` (where rqt_robot_monitor and Foxglove look)."""

    def __init__(self, node, hardware_id: str = "nurbs_cnc"):
        self._node = node
        self._hardware_id = hardware_id
        self._publisher = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS)

    def publish(self, level: int, name: str, message: str, stamp=None, **values) -> None:
        status = DiagnosticStatus(
            level=level,
            name=f"{self._node.get_name()}: {name}",
            message=message,
            hardware_id=self._hardware_id,
            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = stamp if stamp is not None else self._node.get_clock().now().to_msg()
        self._publisher.publish(array)
        # one call site per severity: rclpy refuses a call site whose severity changes
        logger = self._node.get_logger()
        if level == OK:
            logger.info(f"{name}: {message}")
        elif level == WARN:
            logger.warning(f"{name}: {message}")
        else:
            logger.error(f"{name}: {message}")
