"""Bag recording throughput: the writer alone, and the recorder node against a publisher process.

    .venv/bin/python test/benchmarks/bench_bag.py [--quick]

1. Writer alone (no ROS): serialized sensor_msgs/JointState messages (as the 5-axis graph
   sends them) into a bag, without and with zstd chunk compression; messages/s, MB/s of
   payload and CPU share, against the independent ``rosbags`` MCAP writer (peer) and the bare
   ``mcap`` library writer underneath ours (floor), measured in the same run.
2. Recorder node: a publisher process plays the 5-axis graph's traffic, 10 messages per 1 ms
   simulation step (/clock, tool_reference, axis_reference, 5 x axis_effort, joint_states,
   tool_state), at increasing step rates (the Python publisher tops out near 20k msgs/s);
   the recorder (``all:=true``) must record every message. Reports what it recorded, dropped,
   its CPU share of one core, MB/s and memory, without and with zstd, with publisher and
   subscription history depth 1000 and 10000, against a naive recorder on rclpy's
   SingleThreadedExecutor (one callback per message, same writer) as the peer.
3. Player: the recorded bag is played at rate 1 into the recorder; reports the player's
   schedule lateness and whether every message went round.

Timing noise: this machine's 2 vCPUs are shared and stall now and then; run it twice.
"""
from __future__ import annotations

import argparse
import json
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STEP_TOPICS = ["/clock", "/cnc/tool_reference", "/cnc/axis_reference"] + ["/cnc/axis_effort"] * 5 + [
    "/cnc/joint_states", "/cnc/tool_state"]
AXES = ["x", "y", "z", "a", "c"]


# -- 1. writer alone --------------------------------------------------------------------------
def _payloads(count: int) -> list[bytes]:
    import numpy as np
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    out = []
    for k in range(count):
        message = t["sensor_msgs/msg/JointState"](
            header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=k // 1000, nanosec=k % 1000 * 10**6),
                                           frame_id=""),
            name=AXES, position=np.arange(5.0) + k * 1e-3, velocity=np.full(5, 0.1), effort=np.zeros(0))
        out.append(bytes(store.serialize_cdr(message, "sensor_msgs/msg/JointState")))
    return out


def bench_writer(n: int) -> None:
    from mcap.writer import CompressionType, Writer as McapWriter
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer as RosbagsWriter
    from rosbags.typesys import Stores, get_typestore

    from nurbs_cnc.bag.writer import BagWriter, TopicInfo, WriterOptions

    payloads = _payloads(1000)
    size = sum(len(p) for p in payloads) / len(payloads)
    topics = [f"/cnc/t{i}" for i in range(10)]
    store = get_typestore(Stores.ROS2_JAZZY)
    t0 = 1_797_000_000_000_000_000
    print(f"\n== 1. writer alone: {n} JointState messages of {size:.0f} B on 10 topics")
    print(f"{'writer':34s} {'msgs/s':>10s} {'MB/s':>7s} {'CPU':>5s} {'file MB':>8s} {'vs peer':>8s}")

    def run(label, body, path):
        wall, cpu = time.perf_counter(), time.process_time()
        body()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        files = [p for p in Path(path).rglob("*") if p.is_file()] if Path(path).is_dir() else [Path(path)]
        mb = sum(p.stat().st_size for p in files) / 1e6
        return label, n / wall, n * size / wall / 1e6, cpu / wall, mb

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for compression in ("none", "zstd"):
            ours = Path(tmp) / f"ours_{compression}"

            def write_ours():
                with BagWriter(ours, WriterOptions(compression=compression)) as writer:
                    for topic in topics:
                        writer.add_topic(TopicInfo(topic, "sensor_msgs/msg/JointState"))
                    for k in range(n):
                        writer.write(topics[k % 10], payloads[k % 1000], t0 + k * 100_000, t0 + k * 100_000)

            theirs = Path(tmp) / f"rosbags_{compression}"

            def write_rosbags():
                writer = RosbagsWriter(theirs, version=9, storage_plugin=StoragePlugin.MCAP)
                if compression == "zstd":
                    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
                with writer:
                    connections = [writer.add_connection(topic, "sensor_msgs/msg/JointState", typestore=store)
                                   for topic in topics]
                    for k in range(n):
                        writer.write(connections[k % 10], t0 + k * 100_000, payloads[k % 1000])

            bare = Path(tmp) / f"mcap_{compression}.mcap"

            def write_bare():
                with open(bare, "wb") as stream:
                    writer = McapWriter(stream, compression=CompressionType.ZSTD if compression == "zstd"
                                        else CompressionType.NONE)
                    writer.start("ros2", "bench")
                    schema = writer.register_schema("sensor_msgs/msg/JointState", "ros2msg", b"")
                    channels = [writer.register_channel(topic, "cdr", schema) for topic in topics]
                    for k in range(n):
                        writer.add_message(channels[k % 10], t0 + k * 100_000, payloads[k % 1000], t0 + k * 100_000)
                    writer.finish()

            rows[("ours", compression)] = run(f"nurbs_cnc BagWriter ({compression})", write_ours, ours)
            rows[("peer", compression)] = run(f"rosbags Writer, peer ({compression})", write_rosbags, theirs)
            rows[("bare", compression)] = run(f"bare mcap.Writer, floor ({compression})", write_bare, bare)
    for compression in ("none", "zstd"):
        peer = rows[("peer", compression)][1]
        for kind in ("ours", "peer", "bare"):
            label, rate, mbs, share, mb = rows[(kind, compression)]
            print(f"{label:34s} {rate:10.0f} {mbs:7.1f} {share:5.0%} {mb:8.1f} {rate / peer:7.2f}x")


# -- 2. recorder node -------------------------------------------------------------------------
def publisher_main(steps_per_s: float, duration: float, out: str, depth: int) -> None:
    """The 5-axis graph's traffic from one process (run as a child of this script)."""
    from nurbs_cnc.ros import environment

    rclpy = environment.init(args=[])
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    node = rclpy.create_node("bench_graph")
    qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
    kinds = {"/clock": Clock, "/cnc/tool_reference": PoseStamped, "/cnc/axis_reference": JointTrajectory,
             "/cnc/axis_effort": JointState, "/cnc/joint_states": JointState, "/cnc/tool_state": PoseStamped}
    publishers = {name: node.create_publisher(cls, name, qos) for name, cls in kinds.items()}
    deadline = time.monotonic() + 60
    while any(p.get_subscription_count() == 0 for p in publishers.values()):
        if time.monotonic() > deadline:
            raise SystemExit("the recorder never subscribed")
        time.sleep(0.02)
    time.sleep(0.5)
    counts = {name: 0 for name in kinds}
    steps = int(steps_per_s * duration)
    Path(out + ".start").write_text("")
    start = time.perf_counter()
    for k in range(steps):
        stamp = Time(sec=k // 1000, nanosec=(k % 1000) * 1_000_000)
        publishers["/clock"].publish(Clock(clock=stamp))
        pose = PoseStamped()
        pose.header.stamp = stamp
        pose.pose.position.x = k * 1e-3
        publishers["/cnc/tool_reference"].publish(pose)
        reference = JointTrajectory(joint_names=AXES, points=[JointTrajectoryPoint(
            positions=[k * 1e-3] * 5, velocities=[0.1] * 5, accelerations=[0.0] * 5)])
        reference.header.stamp = stamp
        publishers["/cnc/axis_reference"].publish(reference)
        for axis in AXES:
            effort = JointState(name=[axis], effort=[0.5])
            effort.header.stamp = stamp
            publishers["/cnc/axis_effort"].publish(effort)
        state = JointState(name=AXES, position=[k * 1e-3] * 5, velocity=[0.1] * 5)
        state.header.stamp = stamp
        publishers["/cnc/joint_states"].publish(state)
        publishers["/cnc/tool_state"].publish(pose)
        for name in STEP_TOPICS:
            counts[name] += 1
        target = start + (k + 1) / steps_per_s
        while time.perf_counter() < target:
            pass
    elapsed = time.perf_counter() - start
    for publisher in publishers.values():
        publisher.wait_for_all_acked(Duration(seconds=10))
    Path(out).write_text(json.dumps({"counts": counts, "elapsed": elapsed, "steps": steps}))
    node.destroy_node()
    rclpy.try_shutdown()


def naive_recorder_main(output: str, depth: int) -> None:
    """Peer: rclpy SingleThreadedExecutor, one raw callback per message, the same BagWriter."""
    from nurbs_cnc.ros import environment

    rclpy = environment.init(args=[])
    from nurbs_cnc.bag.writer import BagWriter, TopicInfo
    from nurbs_cnc.ros.bag_bridge import message_class
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    node = rclpy.create_node("naive_recorder", enable_rosout=False)
    writer = BagWriter(output)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
    subscribed = set()
    last = 0.0
    while not stop:
        if time.monotonic() - last > 0.1:
            last = time.monotonic()
            for name, types in node.get_topic_names_and_types():
                if name.startswith(("/cnc/", "/clock")) and name not in subscribed:
                    subscribed.add(name)
                    writer.add_topic(TopicInfo(name, types[0]))

                    def callback(data, topic=name):
                        writer.write(topic, data, time.time_ns())
                    node.create_subscription(message_class(types[0]), name, callback, qos, raw=True)
        executor.spin_once(timeout_sec=0.05)
    writer.close()
    node.destroy_node()
    rclpy.try_shutdown()


def _stop(process, timeout=20):
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _cpu(pid) -> float:
    import psutil

    times = psutil.Process(pid).cpu_times()
    return times.user + times.system


def bench_recorder_run(env, tmp: Path, steps_per_s: float, duration: float, compression: str,
                       naive: bool, depth: int) -> dict:
    from nurbs_cnc.bag.metadata import read_metadata

    bag = tmp / f"rec_{'naive' if naive else 'drain'}_{compression}_{int(steps_per_s)}_{depth}"
    report = tmp / f"pub_{bag.name}.json"
    if naive:
        recorder_cmd = [sys.executable, __file__, "naive-recorder", str(bag), str(depth)]
    else:
        recorder_cmd = [sys.executable, "-m", "nurbs_cnc.ros.nodes.bag_recorder", "--ros-args",
                        "-p", f"output:={bag}", "-p", "all:=true", "-p", f"compression:={compression}",
                        "-p", "exclude:=^/(rosout|parameter_events)$", "-p", f"qos_depth:={depth}"]
    recorder = subprocess.Popen(recorder_cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    publisher = None
    try:
        time.sleep(1.0)
        publisher = subprocess.Popen([sys.executable, __file__, "publish", str(steps_per_s), str(duration),
                                      str(report), str(depth)], env=env)
        deadline = time.monotonic() + 60
        marker = Path(str(report) + ".start")
        while not marker.exists():
            if publisher.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("the publisher did not start")
            time.sleep(0.002)
        cpu_start = _cpu(recorder.pid)
        while not report.exists():  # the publishing window: the recorder's CPU over it
            if publisher.poll() is not None and not report.exists():
                raise RuntimeError("the publisher failed")
            if time.monotonic() > deadline:
                raise RuntimeError("the publisher did not finish")
            time.sleep(0.01)
        result = json.loads(report.read_text())
        cpu = _cpu(recorder.pid) - cpu_start
        import psutil

        rss = psutil.Process(recorder.pid).memory_info().rss
        publisher.wait(30)
        time.sleep(0.5)
    finally:
        if publisher is not None:
            _stop(publisher)
        _stop(recorder)
    metadata = read_metadata(bag)
    recorded = {t.topic_metadata.name: t.message_count for t in metadata.topics_with_message_count}
    published = result["counts"]
    total = sum(published.values())
    got = sum(min(recorded.get(name, 0), count) for name, count in published.items())
    size = sum(p.stat().st_size for p in bag.iterdir())
    return {"published": total, "recorded": got, "elapsed": result["elapsed"],
            "rate": total / result["elapsed"], "cpu": cpu, "bag_mb": size / 1e6, "rss": rss,
            "bag": bag}


def bench_recorder(duration: float, rates: list[float]) -> Path | None:
    from nurbs_cnc.ros import environment

    claim = environment.claim_domain_id()
    env = environment.child_environment(domain_id=claim.domain_id)
    tmp = Path(tempfile.mkdtemp(prefix="bench_bag_"))
    print(f"\n== 2. recorder node vs a publisher process: 10 messages per simulation step, {duration:.0f} s each")
    print(f"{'recorder':22s} {'depth':>6s} {'steps/s':>7s} {'msgs/s':>8s} {'recorded':>9s} {'dropped':>8s} "
          f"{'CPU':>5s} {'MB/s':>6s} {'RSS MB':>7s}")
    keep = None
    configurations = (("drain loop (none)", "none", False, 1000), ("drain loop (zstd)", "zstd", False, 1000),
                      ("naive executor, peer", "none", True, 1000), ("drain loop (none)", "none", False, 10000))
    try:
        for rate in rates:
            for label, compression, naive, depth in configurations:
                run = bench_recorder_run(env, tmp, rate, duration, compression, naive, depth)
                share = run["cpu"] / run["elapsed"]  # of one core, over the publishing window
                print(f"{label:22s} {depth:6d} {rate:7.0f} {run['rate']:8.0f} {run['recorded']:9d} "
                      f"{run['published'] - run['recorded']:8d} {share:5.0%} "
                      f"{run['bag_mb'] / run['elapsed']:6.2f} {run['rss'] / 1e6:7.0f}")
                if keep is None and not naive and compression == "none":
                    keep = run["bag"]
        return keep
    finally:
        if keep is None:
            shutil.rmtree(tmp, ignore_errors=True)
        claim.release()


# -- 3. player --------------------------------------------------------------------------------
def bench_player(bag: Path) -> None:
    from nurbs_cnc.bag.metadata import read_metadata
    from nurbs_cnc.ros import environment

    claim = environment.claim_domain_id()
    env = environment.child_environment(domain_id=claim.domain_id)
    out = bag.parent / "replayed"
    source = read_metadata(bag)
    print(f"\n== 3. player at rate 1 into the recorder: {source.message_count} messages over "
          f"{source.duration_ns / 1e9:.1f} s")
    recorder = subprocess.Popen([sys.executable, "-m", "nurbs_cnc.ros.nodes.bag_recorder", "--ros-args",
                                 "-p", f"output:={out}", "-p", "topics:=" + json.dumps(
                                     sorted({t.topic_metadata.name for t in source.topics_with_message_count}))],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        wall = time.perf_counter()
        played = subprocess.run([sys.executable, "-m", "nurbs_cnc.cli.main", "bag", "play", str(bag),
                                 "--wait-for-subscribers", "30", "--delay", "0.5"],
                                env=env, capture_output=True, text=True, timeout=300)
        wall = time.perf_counter() - wall
        time.sleep(0.5)
    finally:
        _stop(recorder)
        claim.release()
    print(played.stdout.strip() or played.stderr.strip()[-500:])
    replayed = read_metadata(out)
    print(f"round trip: {replayed.message_count} of {source.message_count} messages recorded again "
          f"(player process wall time {wall:.1f} s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer messages, shorter runs")
    args = parser.parse_args()
    bench_writer(50_000 if args.quick else 200_000)
    bag = bench_recorder(2.0 if args.quick else 4.0, [1000.0, 2000.0] if args.quick else [1000.0, 2000.0, 3000.0])
    if bag is not None:
        try:
            bench_player(bag)
        finally:
            shutil.rmtree(bag.parent, ignore_errors=True)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "publish":
        publisher_main(float(sys.argv[2]), float(sys.argv[3]), sys.argv[4], int(sys.argv[5]))
    elif len(sys.argv) > 1 and sys.argv[1] == "naive-recorder":
        naive_recorder_main(sys.argv[2], int(sys.argv[3]))
    else:
        main()
