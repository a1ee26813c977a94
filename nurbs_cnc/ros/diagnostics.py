"""``/diagnostics`` publishing: events as they happen, and every component's status at 1 Hz.

* Events (:meth:`Diagnostics.publish`): one DiagnosticStatus named ``<node>: <topic>`` per event
  (a fit, a limit violation, an emergency stop, the end of a run), logged too.
* Periodic statuses (:class:`Updater`, the shape of diagnostic_updater's ``Updater``): a node
  registers tasks, each a name, a hardware_id (``<machine>/<axis>`` for an axis, ``<machine>/<node>``
  for a node) and a function returning ``(level, message, values)``; every ``period`` seconds all of
  them go out in one DiagnosticArray. The period runs on the steady clock, not on /clock: a
  stalled or held graph, whose simulated time stands still, is exactly when an operator needs
  its status (diagnostic_updater's own timer follows the node's clock). The array's stamp is the
  node's clock, simulated time under use_sim_time, like every other stamp of a run.
  Values are strings (DiagnosticStatus' KeyValue), SI with the unit in the key (``_m``, ``_s``,
  ``_V``); messages are short and stable ("ok", "saturating", ...) so that a viewer or a report
  can collapse repeats.
"""
from __future__ import annotations

from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from nurbs_cnc.ros.qos import DIAGNOSTICS

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
#: seconds between periodic statuses (diagnostic_updater's default period)
PERIOD = 1.0


def _values(values: dict) -> list[KeyValue]:
    return [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]      # floats exactly (repr)


class Diagnostics:
    """Publishes to the global ``/diagnostics`` (where rqt_robot_monitor and Foxglove look)."""

    def __init__(self, node, hardware_id: str = "nurbs_cnc"):
        self._node = node
        self._hardware_id = hardware_id
        self._publisher = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS)

    def status(self, level: int, name: str, message: str, hardware_id: str | None = None,
               **values) -> DiagnosticStatus:
        return DiagnosticStatus(level=level, name=f"{self._node.get_name()}: {name}", message=message,
                                hardware_id=self._hardware_id if hardware_id is None else hardware_id,
                                values=_values(values))

    def send(self, statuses, stamp=None) -> None:
        array = DiagnosticArray(status=list(statuses))
        array.header.stamp = stamp if stamp is not None else self._node.get_clock().now().to_msg()
        self._publisher.publish(array)

    def publish(self, level: int, name: str, message: str, stamp=None, **values) -> None:
        """One event: published and logged."""
        self.send([self.status(level, name, message, **values)], stamp)
        # one call site per severity: rclpy refuses a call site whose severity changes
        logger = self._node.get_logger()
        if level == OK:
            logger.info(f"{name}: {message}")
        elif level == WARN:
            logger.warning(f"{name}: {message}")
        else:
            logger.error(f"{name}: {message}")


Task = Callable[[], tuple]


class PeakMonitor:
    """Peaks of a few per-step values over one status period: ``add(value, ...)`` per step
    (one call, no allocation), ``take()`` -> (count, peaks of |value|, last values) and a new
    period."""

    __slots__ = ("count", "peaks", "last")

    def __init__(self, n: int):
        self.peaks = [0.0] * n
        self.last = (0.0,) * n
        self.count = 0

    def add(self, *values: float) -> None:
        peaks = self.peaks
        for i, v in enumerate(values):
            if v > peaks[i] or -v > peaks[i]:
                peaks[i] = abs(v)
        self.last = values
        self.count += 1

    def take(self) -> tuple[int, list[float], tuple]:
        out = self.count, self.peaks, self.last
        self.count, self.peaks = 0, [0.0] * len(self.peaks)
        return out


class Updater:
    """A node's periodic statuses (see the module docstring): ``add(name, hardware_id, task)``,
    ``force_update()`` to send them now (a run's end, so its last period is not lost)."""

    def __init__(self, diagnostics: Diagnostics, node, period: float = PERIOD):
        self._diagnostics = diagnostics
        self._tasks: list[tuple[str, str, Task]] = []
        self._timer = node.create_timer(period, self.force_update, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, name: str, hardware_id: str, task: Task) -> None:
        self._tasks.append((name, hardware_id, task))

    def force_update(self) -> None:
        statuses = []
        for name, hardware_id, task in self._tasks:
            level, message, values = task()
            statuses.append(self._diagnostics.status(level, name, message, hardware_id, **values))
        if statuses:
            self._diagnostics.send(statuses)
