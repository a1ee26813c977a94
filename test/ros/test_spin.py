"""The wait-set executor: bursts drained in one wake-up, timers, services and clients, entities
created while spinning, coroutine callbacks; SIGTERM ends a node process cleanly."""
from __future__ import annotations

import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def context():
    from rclpy.context import Context

    from nurbs_cnc.ros import environment

    ctx = Context()
    environment.init(args=[], context=ctx)
    yield ctx
    ctx.try_shutdown()


def _node(context, name):
    import rclpy

    return rclpy.create_node(name, context=context, enable_rosout=False, start_parameter_services=False)


def test_a_burst_is_drained_in_one_wake_up_in_order(context):
    from std_msgs.msg import Int32

    from nurbs_cnc.ros import qos
    from nurbs_cnc.ros.rclpy_private import WaitSetExecutor

    node = _node(context, "burst")
    got = []
    node.create_subscription(Int32, "burst", lambda m: got.append(m.data), qos.STREAM_LIVE)
    pub = node.create_publisher(Int32, "burst", qos.STREAM)
    executor = WaitSetExecutor(context=context)
    executor.add_node(node)
    executor.spin_once(0.01)                       # builds the sets (idle: nothing arrives)
    for i in range(50):
        pub.publish(Int32(data=i))                 # same participant: in the reader's history at once
    before = executor.wake_ups
    executor.spin_once(1.0)
    assert got == list(range(50)) and executor.wake_ups - before == 1
    executor.shutdown()
    node.destroy_node()


def test_timers_services_and_clients_and_entities_added_while_spinning(context):
    from std_msgs.msg import Int32
    from std_srvs.srv import SetBool

    from nurbs_cnc.ros import qos
    from nurbs_cnc.ros.rclpy_private import WaitSetExecutor

    server, user = _node(context, "server"), _node(context, "user")
    ticks = []
    server.create_timer(0.01, lambda: ticks.append(time.monotonic()))

    def answer(request, response):
        response.success, response.message = True, f"got {request.data}"
        return response

    server.create_service(SetBool, "toggle", answer)
    client = user.create_client(SetBool, "toggle")
    executor = WaitSetExecutor(context=context)
    for n in (server, user):
        executor.add_node(n)
    deadline = time.monotonic() + 10.0
    while not client.service_is_ready() and time.monotonic() < deadline:
        executor.spin_once(0.05)
    future = client.call_async(SetBool.Request(data=True))
    while not future.done() and time.monotonic() < deadline:
        executor.spin_once(0.05)
    assert future.done() and future.result().message == "got True"
    got = []
    user.create_subscription(Int32, "late", lambda m: got.append(m.data), qos.STREAM_LIVE)   # wakes the executor
    pub = server.create_publisher(Int32, "late", qos.STREAM)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        pub.publish(Int32(data=7))
        executor.spin_once(0.02)
    assert got and set(got) == {7}
    # The loop above hands most wake-ups to the subscription; spin on for the timer alone, so the
    # period is measured over enough ticks however the publications happened to fall.
    end = time.monotonic() + 5.0
    while len(ticks) <= 30 and time.monotonic() < end:
        executor.spin_once(0.05)
    periods = [b - a for a, b in zip(ticks, ticks[1:])]
    assert len(ticks) > 10 and sorted(periods)[len(periods) // 2] == pytest.approx(0.01, abs=0.005)
    executor.shutdown()
    for n in (server, user):
        n.destroy_node()


def test_a_coroutine_callback_runs_to_its_end_or_is_refused(context):
    from std_msgs.msg import Int32

    from nurbs_cnc.ros import qos
    from nurbs_cnc.ros.rclpy_private import WaitSetExecutor

    node = _node(context, "coro")
    got = []

    async def finishes(msg):
        got.append(msg.data)

    class Suspends:
        def __await__(self):
            yield

    async def suspends(msg):
        await Suspends()

    node.create_subscription(Int32, "a", finishes, qos.STREAM_LIVE)
    node.create_subscription(Int32, "b", suspends, qos.STREAM_LIVE)
    pa, pb = node.create_publisher(Int32, "a", qos.STREAM), node.create_publisher(Int32, "b", qos.STREAM)
    executor = WaitSetExecutor(context=context)
    executor.add_node(node)
    pa.publish(Int32(data=3))
    executor.spin_once(1.0)
    assert got == [3]
    pb.publish(Int32(data=4))
    with pytest.raises(RuntimeError, match="suspended"):
        executor.spin_once(1.0)
    executor.shutdown()
    node.destroy_node()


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


@pytest.mark.parametrize("kind", ["waitset", "events"])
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
