"""metadata.yaml: rosbag2 version 9 layout, round trip, older versions, bad files."""
from __future__ import annotations

import shutil

import pytest
import yaml

from nurbs_cnc.bag.metadata import (BagMetadata, FileInformation, TopicInformation, TopicMetadata,
                                    read_metadata, write_metadata)
from nurbs_cnc.bag.qos import QosProfile
from nurbs_cnc.bag.writer import BagWriter, TopicInfo
from nurbs_cnc.core.errors import InputError

# The key order of rosbag2_storage's YAML encoder (convert<BagMetadata>::encode, Jazzy).
ROSBAG2_KEYS = ["version", "storage_identifier", "duration", "starting_time", "message_count",
                "topics_with_message_count", "compression_format", "compression_mode",
                "relative_file_paths", "files", "custom_data", "ros_distro"]
TOPIC_KEYS = ["name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"]
QOS_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def _keys(node, prefix=""):
    """Every key path of a YAML document (list items collapsed to [])."""
    paths = set()
    if isinstance(node, dict):
        for key, value in node.items():
            paths.add(prefix + key)
            paths |= _keys(value, prefix + key + ".")
    elif isinstance(node, list):
        for item in node:
            paths |= _keys(item, prefix + "[].")
    return paths


def _sample() -> BagMetadata:
    latched = QosProfile(history="unknown", depth=0, durability="transient_local", deadline_ns=5_500_000_000)
    return BagMetadata(
        topics_with_message_count=[
            TopicInformation(TopicMetadata("/cnc/toolpath", "std_msgs/msg/String", "cdr", [latched], "RIHS01_ab"), 1),
            TopicInformation(TopicMetadata("/clock", "rosgraph_msgs/msg/Clock", "cdr", [QosProfile(), QosProfile(reliability="best_effort")]), 20),
        ],
        files=[FileInformation("run_0.mcap", 1_700_000_000_123_456_789, 2_000_000_000, 21)],
        starting_time_ns=1_700_000_000_123_456_789, duration_ns=2_000_000_000, message_count=21,
        custom_data={"machine": "five_axis_trt"})


def test_layout_is_rosbag2_version_9():
    document = yaml.safe_load(_sample().to_yaml())
    info = document["rosbag2_bagfile_information"]
    assert list(info) == ROSBAG2_KEYS
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    topic = info["topics_with_message_count"][0]["topic_metadata"]
    assert list(topic) == TOPIC_KEYS
    qos = topic["offered_qos_profiles"][0]
    assert list(qos) == QOS_KEYS
    assert qos["durability"] == "transient_local" and qos["history"] == "unknown"
    assert qos["deadline"] == {"sec": 5, "nsec": 500000000}
    assert qos["lifespan"] == {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["files"][0]["starting_time"] == {"nanoseconds_since_epoch": 1_700_000_000_123_456_789}


def test_same_keys_as_the_independent_rosbags_writer(tmp_path, cdr, typestore):
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(tmp_path / "theirs", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/a", "std_msgs/msg/String", typestore=typestore)
        writer.write(connection, 5, cdr.string("x"))
    with BagWriter(tmp_path / "ours") as writer:
        writer.add_topic(TopicInfo("/a", "std_msgs/msg/String", [QosProfile()]))
        writer.write("/a", cdr.string("x"), 5)
    theirs = yaml.safe_load((tmp_path / "theirs" / "metadata.yaml").read_text())
    ours = yaml.safe_load((tmp_path / "ours" / "metadata.yaml").read_text())
    theirs_keys = _keys(theirs)
    assert _keys(ours) - theirs_keys == {  # rosbags writes no QoS for a connection without any
        f"rosbag2_bagfile_information.topics_with_message_count.[].topic_metadata.offered_qos_profiles.[].{k}"
        for k in QOS_KEYS
    } | {f"rosbag2_bagfile_information.topics_with_message_count.[].topic_metadata.offered_qos_profiles.[].{k}.{t}"
         for k in ("deadline", "lifespan", "liveliness_lease_duration") for t in ("sec", "nsec")}
    assert theirs_keys <= _keys(ours)


def test_round_trip(tmp_path):
    write_metadata(tmp_path, _sample())
    assert read_metadata(tmp_path) == _sample()
    assert not list(tmp_path.glob(".*.tmp"))


def test_reads_version_8_integer_qos_in_a_string(tmp_path):
    qos_text = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n"
                "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
                "  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n"
                "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
                "  avoid_ros_namespace_conventions: false\n")
    document = {"rosbag2_bagfile_information": {
        "version": 8, "storage_identifier": "mcap", "duration": {"nanoseconds": 10},
        "starting_time": {"nanoseconds_since_epoch": 3}, "message_count": 2,
        "topics_with_message_count": [{"message_count": 2, "topic_metadata": {
            "name": "/a", "type": "std_msgs/msg/String", "serialization_format": "cdr",
            "offered_qos_profiles": qos_text, "type_description_hash": "RIHS01_x"}}],
        "compression_format": "", "compression_mode": "", "relative_file_paths": ["a_0.mcap"],
        "files": [{"path": "a_0.mcap", "starting_time": {"nanoseconds_since_epoch": 3},
                   "duration": {"nanoseconds": 10}, "message_count": 2}],
        "custom_data": None, "ros_distro": "iron"}}
    (tmp_path / "metadata.yaml").write_text(yaml.safe_dump(document))
    metadata = read_metadata(tmp_path)
    qos = metadata.topic("/a").topic_metadata.offered_qos_profiles[0]
    assert (qos.history, qos.reliability, qos.durability, qos.liveliness) == (
        "unknown", "reliable", "transient_local", "automatic")
    assert qos.deadline_ns == 2**63 - 1  # Foxy-era Fast DDS "infinite" is read as infinite
    assert metadata.ros_distro == "iron" and metadata.version == 8


def test_bad_metadata_names_the_file_and_the_problem(tmp_path):
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n")
    with pytest.raises(InputError, match="metadata.yaml.*storage_identifier|metadata.yaml.*missing"):
        read_metadata(tmp_path)
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 10\n")
    with pytest.raises(InputError, match="version 10 is not supported"):
        read_metadata(tmp_path)
    (tmp_path / "metadata.yaml").write_text("[: not yaml")
    with pytest.raises(InputError, match="not YAML"):
        read_metadata(tmp_path)
    shutil.rmtree(tmp_path)
    with pytest.raises(InputError, match="does not exist"):
        read_metadata(tmp_path)
