"""SIGINT/SIGTERM as a stop request, for every nurbs_cnc process that runs rclpy.

rclpy's own handlers shut the context down at once; a node that must still hand its last
samples over (:func:`nurbs_cnc.ros.spin.flush_streams`), a recorder that must finish its bag and
a player that must close its reader want the signal to end their loop instead.
"""
from __future__ import annotations

import signal
import threading

import rclpy.signals


class StopOnSignal:
    """Installs handlers that set ``event`` on SIGINT/SIGTERM (rclpy's are uninstalled first);
    ``restore()`` puts the previous handlers back. Create it after anything that installs
    handlers of its own (rclpy.init, the EventsExecutor)."""

    def __init__(self):
        self.event = threading.Event()
        rclpy.signals.uninstall_signal_handlers()
        self._previous = {sig: signal.signal(sig, self._handler) for sig in (signal.SIGINT, signal.SIGTERM)}

    @property
    def requested(self) -> bool:
        return self.event.is_set()

    def _handler(self, signum, frame) -> None:
        self.event.set()

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
