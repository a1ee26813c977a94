"""The recorder node against a publisher process: every message, byte for byte, latched topics
included; SIGINT finishes the bag; after SIGKILL the complete chunks are recovered."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from nurbs_cnc.bag.recovery import scan
from nurbs_cnc.cli.main import main as cli

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]
RECORDER = "nurbs_cnc.ros.nodes.bag_recorder"


def _same(recorded, published):
    """Equal payloads, in order, up to trailing alignment padding: the payload DDS delivers and
    the one rclpy's serialize_message returns may end in a different number (< 8) of zero
    bytes; the bag holds what DDS delivered."""
    if len(recorded) != len(published):
        return False
    for r, p in zip(recorded, published):
        n = min(len(r), len(p))
        tail = r[n:] + p[n:]
        if r[:n] != p[:n] or len(tail) >= 16 or set(tail) - {"0"}:
            return False
    return True


def _read(bag, typestore):
    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=typestore) as reader:
        got: dict[str, list[str]] = {}
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            got.setdefault(connection.topic, []).append(bytes(raw).hex())
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        return got, reader.message_count, qos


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

    got, count, qos = _read(bag, typestore)
    for topic, messages in published.items():
        assert _same(got.get(topic, []), messages), f"{topic}: {len(got.get(topic, []))} of {len(messages)}"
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
    got, _, qos = _read(bag, typestore)
    assert set(got) == {"/u/a"}
    assert qos["/u/a"][0].reliability.name == "BEST_EFFORT"
    # best effort on loopback loses little; whatever arrived is in order and unaltered
    assert len(got["/u/a"]) >= 0.9 * len(published["/u/a"])
    index = {h.rstrip("0"): k for k, h in enumerate(published["/u/a"])}  # padding-blind key
    positions = [index[h.rstrip("0")] for h in got["/u/a"]]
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

    got, count, _ = _read(bag, typestore)
    assert count == found.message_count
    for topic in ("/k/a", "/k/b"):
        kept = got.get(topic, [])
        assert _same(kept, published[topic][:len(kept)])  # a prefix: nothing reordered or altered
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
