"""Schema text in rosbag2's layout, checked against the .msg files, against rosbags' own type
store (the independent definition of every Jazzy type) and by decoding CDR with mcap_ros2."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from nurbs_cnc.bag.schema import (DELIMITER, MessageDefinitionCache, dependencies,
                                  message_definition, type_description_hash)
from nurbs_cnc.core.errors import InputError

TYPES = [
    "sensor_msgs/msg/JointState",
    "trajectory_msgs/msg/JointTrajectory",
    "diagnostic_msgs/msg/DiagnosticArray",
    "nav_msgs/msg/Path",
    "geometry_msgs/msg/PoseStamped",
    "rosgraph_msgs/msg/Clock",
    "std_msgs/msg/String",
]


def _msg_file(name: str) -> str:
    package, _, type_name = name.replace("/msg/", "/").partition("/")
    return (Path(sys.prefix) / "share" / package / "msg" / f"{type_name}.msg").read_text()


def _sections(text: str) -> list[tuple[str | None, str]]:
    """(dependency name or None for the root, its text)."""
    parts = text.split("\n" + DELIMITER)
    sections = [(None, parts[0])]
    for part in parts[1:]:
        head, _, body = part.partition("\n")
        assert head.startswith("MSG: "), head
        sections.append((head[len("MSG: "):], body))
    return sections


def _closure(typestore, name: str) -> set[str]:
    """Every message type ``name`` refers to, transitively, from rosbags' type store."""
    found: set[str] = set()

    def visit(type_name):
        for _, (kind, detail) in typestore.fielddefs[type_name][1]:
            nested = None
            if kind.name == "NAME":
                nested = detail
            elif kind.name in ("ARRAY", "SEQUENCE") and detail[0][0].name == "NAME":
                nested = detail[0][1]
            if nested and nested not in found:
                found.add(nested)
                visit(nested)

    visit(name)
    return found


@pytest.mark.parametrize("name", TYPES)
def test_each_dependency_once_in_rosbag2_layout(name, typestore):
    definition = message_definition(name)
    sections = _sections(definition.text)
    assert sections[0][1] == _msg_file(name)
    names = [dep for dep, _ in sections[1:]]
    assert names == list(definition.dependencies)
    assert len(names) == len(set(names)), "a dependency appears twice"
    for dep, body in sections[1:]:
        assert "/msg/" not in dep  # named as written in the field declaration
        assert body == _msg_file(dep.replace("/", "/msg/"))
    expected = {t.replace("/msg/", "/") for t in _closure(typestore, name)}
    assert set(names) == expected


def test_dependency_order_is_depth_first_sorted():
    # std_msgs/Header (with its Time) before trajectory_msgs/JointTrajectoryPoint (with Duration)
    assert message_definition("trajectory_msgs/msg/JointTrajectory").dependencies == (
        "std_msgs/Header", "builtin_interfaces/Time",
        "trajectory_msgs/JointTrajectoryPoint", "builtin_interfaces/Duration")
    assert message_definition("diagnostic_msgs/msg/DiagnosticArray").dependencies == (
        "diagnostic_msgs/DiagnosticStatus", "diagnostic_msgs/KeyValue",
        "std_msgs/Header", "builtin_interfaces/Time")
    assert message_definition("sensor_msgs/msg/JointState").dependencies == (
        "std_msgs/Header", "builtin_interfaces/Time")
    assert message_definition("std_msgs/msg/String").dependencies == ()


@pytest.mark.parametrize("name", TYPES)
def test_rosbags_parses_the_text_into_its_own_definition(name, typestore):
    from rosbags.typesys import get_types_from_msg

    definition = message_definition(name)
    for dep, body in _sections(definition.text):
        type_name = name if dep is None else dep.replace("/", "/msg/")
        parsed = get_types_from_msg(body, type_name)
        assert parsed[type_name][1] == typestore.fielddefs[type_name][1]


def test_mcap_ros2_decodes_cdr_with_the_schema(cdr):
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    definition = message_definition("sensor_msgs/msg/JointState")
    schema = Schema(id=1, name=definition.name, encoding=definition.encoding, data=definition.data)
    decode = DecoderFactory().decoder_for("cdr", schema)
    message = decode(cdr.joint_state(1234))
    assert list(message.name) == ["x", "y", "z", "a", "c"]
    assert list(message.position) == [1234.0, 1235.0, 1236.0, 1237.0, 1238.0]
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (1, 234000000)
    assert message.header.frame_id == "machine"


@pytest.mark.parametrize("name", ["sensor_msgs/msg/JointState", "diagnostic_msgs/msg/DiagnosticArray"])
def test_type_hash_matches_rosbags_rihs01(name, typestore):
    assert type_description_hash(name) == typestore.hash_rihs01(name)


def test_dependency_parser_skips_comments_constants_and_primitives():
    text = ("# std_msgs/Header is mentioned in a comment\n"
            "uint8 MODE_A=1\n"
            "string<=8 short_name\n"
            "float64[9] covariance\n"
            "Point[] points  # a bare name is in this package\n"
            "builtin_interfaces/Time[<=3] stamps\n")
    assert dependencies(text, "geometry_msgs") == {"geometry_msgs/Point", "builtin_interfaces/Time"}


@pytest.mark.parametrize("bad", ["JointState", "sensor_msgs/srv/JointState", "a/b/c/d", "", "9pkg/msg/X"])
def test_malformed_type_names_are_refused(bad):
    with pytest.raises(InputError, match="pkg/msg/Type"):
        message_definition(bad)


def test_unknown_type_names_the_searched_prefixes(tmp_path):
    cache = MessageDefinitionCache(prefixes=[tmp_path])
    with pytest.raises(InputError, match=str(tmp_path)) as error:
        cache.definition("sensor_msgs/msg/JointState")
    assert "sensor_msgs/msg/JointState.msg" in str(error.value)
