"""The recorder node against a publisher process: every message, unaltered, latched topics
included; SIGINT finishes the bag; after SIGKILL the complete chunks are recovered."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from nurbs_cnc.bag.recovery import scan
from nurbs_cnc.cli.main import main as cli

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]
RECORDER = "nurbs_cnc.ros.nodes.bag_recorder"


def _canonical(typestore, type_name: str, message) -> str:
    """A message serialized by rosbags, as hex: CDR with zeroed padding."""
    return typestore.serialize_cdr(message, type_name).hex()


def _read(bag, typestore):
    """({topic: [payload hex, ...]}, message count, {topic: offered QoS}, expected), read by
    rosbags. Each recorded payload is deserialized and serialized again by rosbags (so
    compared field for field, every byte of content, whatever DDS left in its padding);
    ``expected(topic, published)`` serializes the publisher helper's messages the same way."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=typestore) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        got: dict[str, list[str]] = {}
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            got.setdefault(connection.topic, []).append(_canonical(typestore, connection.msgtype, message))
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        count = reader.message_count

    def expected(topic, published):
        return [_canonical(typestore, types[topic], _helper_message(typestore, types[topic], item))
                for item in published]
    return got, count, qos, expected


def _helper_message(typestore, type_name: str, item):
    """The message publisher.py sent: a String's data, or JointState number k."""
    t = typestore.types
    if type_name == "std_msgs/msg/String":
        return t[type_name](data=item)
    sec, nanosec = divmod(item, 1000)
    header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id="")
    return t[type_name](header=header, name=["x", "y", "z", "a", "c"], position=np.full(5, float(item)),
                        velocity=np.full(5, 0.5), effort=np.empty(0))


def test_records_every_message_of_every_topic_including_latched(tmp_path, processes, wait_json, typestore):
    from nurbs_cnc.bag.metadata import read_metadata

    streams = ["/t/joint_states", "/t/tool_state"]
    report = tmp_path / "published.json"
    publisher = processes.helper("publisher.py", report, "--topics", *streams, "--count", 3000,
                                 "--period", 0.0005, "--latched", "/t/toolpath",
                                 log=tmp_path / "publisher.log")
    time.sleep(1.0)  # the latched document is out before the recorder exists
    bag = tmp_path / "run"
    recorder = processes.start("--ros-args", "-p", f"output:={bag}", "-p", "all:=true",
                               "-p", "compression:=zstd", module=RECORDER, log=tmp_path / "recorder.log")
    published = wait_json(report, 90, publisher)
    time.sleep(0.5)
    assert processes.stop(recorder) == 0, (tmp_path / "recorder.log").read_text()

    got, count, qos, expected = _read(bag, typestore)
    for topic, messages in published.items():
        assert topic in got, f"{topic}: nothing recorded"
        assert got[topic] == expected(topic, messages), f"{topic}: {len(got[topic])} of {len(messages)}"
    metadata = read_metadata(bag)
    assert count == metadata.message_count
    assert {t.topic_metadata.name: t.message_count for t in metadata.topics_with_message_count} == \
        {topic: len(got.get(topic, [])) for topic in qos}
    assert qos["/t/toolpath"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/t/joint_states"][0].durability.name == "VOLATILE"
    assert qos["/t/joint_states"][0].reliability.name == "RELIABLE"
    assert metadata.topic("/t/joint_states").topic_metadata.type_description_hash.startswith("RIHS01_")


def test_only_the_given_topics_and_best_effort_publishers(tmp_path, processes, wait_json, typestore):
    report = tmp_path / "published.json"
    bag = tmp_path / "some"
    recorder = processes.start("--ros-args", "-p", f"output:={bag}", "-p", "topics:=['/u/a']",
                               module=RECORDER, log=tmp_path / "recorder.log")
    publisher = processes.helper("publisher.py", report, "--topics", "/u/a", "/u/b", "--count", 200,
                                 "--period", 0.002, "--best-effort", "--ack-timeout", "0.5")
    # /u/b has no subscriber, so the publisher waits: give it one by recording it elsewhere
    other = processes.start("--ros-args", "-r", "__node:=other_recorder", "-p", f"output:={tmp_path / 'b'}",
                            "-p", "topics:=['/u/b']", module=RECORDER)
    published = wait_json(report, 90, publisher)
    time.sleep(0.3)
    assert processes.stop(recorder, sig=signal.SIGTERM) == 0  # SIGTERM finishes the bag too
    assert processes.stop(other) == 0
    got, _, qos, expected = _read(bag, typestore)
    assert set(got) == {"/u/a"}
    assert qos["/u/a"][0].reliability.name == "BEST_EFFORT"
    # best effort on loopback loses little; whatever arrived is in order and unaltered
    assert len(got["/u/a"]) >= 0.9 * len(published["/u/a"])
    index = {h: k for k, h in enumerate(expected("/u/a", published["/u/a"]))}
    positions = [index[h] for h in got["/u/a"]]
    assert positions == sorted(positions)


def test_sigkilled_recorder_is_recovered_up_to_its_last_chunk(tmp_path, processes, wait_json, typestore, capsys):
    report = tmp_path / "published.json"
    progress = tmp_path / "progress"
    bag = tmp_path / "killed"
    recorder = processes.start("--ros-args", "-p", f"output:={bag}", "-p", "all:=true",
                               "-p", "chunk_interval:=0.2", module=RECORDER, log=tmp_path / "recorder.log")
    publisher = processes.helper("publisher.py", report, "--topics", "/k/a", "/k/b", "--count", 4000,
                                 "--period", 0.001, "--progress", progress, "--ack-timeout", "1")
    deadline = time.monotonic() + 60
    while not progress.exists() or int(progress.read_text() or 0) < 2000:
        assert time.monotonic() < deadline and publisher.poll() is None
        time.sleep(0.05)
    processes.stop(recorder, sig=9)
    published = wait_json(report, 60, publisher)

    assert not (bag / "metadata.yaml").exists()
    found = scan(bag / "killed_0.mcap")
    assert not found.complete and found.message_count > 0
    assert cli(["bag", "info", str(bag)]) == 1
    assert "INCOMPLETE" in capsys.readouterr().out
    assert cli(["bag", "recover", str(bag)]) == 0
    out = capsys.readouterr().out
    assert f"recovered {found.message_count} messages" in out

    got, count, _, expected = _read(bag, typestore)
    assert count == found.message_count
    for topic in ("/k/a", "/k/b"):
        kept = got.get(topic, [])
        assert kept == expected(topic, published[topic][:len(kept)])  # a prefix: nothing reordered or altered
    assert 1500 <= len(got["/k/a"]) + len(got["/k/b"]) < 4000


def test_bad_parameters_are_one_clear_error(tmp_path):
    from nurbs_cnc.ros import environment

    for params, message in ((["-p", f"output:={tmp_path / 'x'}"], "nothing to record"),
                            (["-p", "all:=true", "-p", "compression:=gzip"], "compression must be one of"),
                            (["-p", "all:=true", "-p", "exclude:=(("], "exclude is not a regular expression")):
        done = subprocess.run([sys.executable, "-m", RECORDER, "--ros-args", *params],
                              env=environment.child_environment(), capture_output=True, text=True,
                              timeout=60, cwd=tmp_path)
        assert done.returncode == 2, done.stderr
        assert message in done.stderr
