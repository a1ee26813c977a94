"""The executors a node spins on (rclpy's own), and SIGINT/SIGTERM ending a node process
cleanly on each."""
from __future__ import annotations

import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros


def test_auto_is_the_events_executor_and_an_unknown_kind_is_named(context):
    from nurbs_cnc.ros.spin import make_executor, resolve

    executor = make_executor("auto", context=context)
    try:
        assert type(executor).__name__ == "EventsExecutor"      # rclpy.experimental's
    finally:
        executor.shutdown()
    assert resolve("single") == "single"
    with pytest.raises(ValueError, match=r"executor must be one of \('auto', 'events', 'single'\), got 'waitset'"):
        resolve("waitset")


SIGNALLED = r'''
import sys
from nurbs_cnc.ros import environment
rclpy = environment.init(args=[])
from nurbs_cnc.ros.spin import spin
node = rclpy.create_node("signalled", enable_rosout=False)
node.create_timer(0.05, lambda: None)
print("spinning", flush=True)
spin([node], kind=sys.argv[1])
print("clean end", flush=True)
'''


@pytest.mark.parametrize("kind", ["events", "single"])
@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_a_signal_ends_the_spin_loop_cleanly(signal_name, kind):
    import signal

    process = subprocess.Popen([sys.executable, "-c", SIGNALLED, kind], stdout=subprocess.PIPE, text=True)
    try:
        assert process.stdout.readline().strip() == "spinning"
        time.sleep(0.3)
        process.send_signal(getattr(signal, signal_name))
        out, _ = process.communicate(timeout=10)
    finally:
        process.kill()
    assert process.returncode == 0 and "clean end" in out
