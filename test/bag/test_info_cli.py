"""``nurbs-cnc bag info`` (like ``ros2 bag info``) and the CLI's handling of bad input."""
from __future__ import annotations

import re

import pytest

from nurbs_cnc.bag.info import bag_info
from nurbs_cnc.bag.qos import QosProfile
from nurbs_cnc.bag.writer import BagWriter, TopicInfo, WriterOptions
from nurbs_cnc.cli.main import main as cli

T0 = 1_797_000_000_000_000_000


@pytest.fixture
def bag(tmp_path, cdr):
    path = tmp_path / "run"
    with BagWriter(path, WriterOptions(compression="zstd")) as writer:
        writer.add_topic(TopicInfo("/clock", "rosgraph_msgs/msg/Clock"))
        writer.add_topic(TopicInfo("/cnc/joint_states", "sensor_msgs/msg/JointState",
                                   [QosProfile(durability="transient_local")]))
        for k in range(250):
            writer.write("/cnc/joint_states", cdr.joint_state(k), T0 + k * 4_000_000)
    return path


def test_info_lists_what_metadata_says(bag, capsys):
    assert cli(["bag", "info", str(bag)]) == 0
    out = capsys.readouterr().out
    fields = dict(re.findall(r"^([A-Za-z ]+):\s+(.*)$", out, flags=re.M))
    assert fields["Files"] == "run_0.mcap"
    assert fields["Storage id"] == "mcap" and fields["ROS Distro"] == "jazzy"
    assert fields["Messages"] == "250"
    assert fields["Duration"] == "0.996000000s"
    assert fields["Start"].endswith(f"({T0 // 10**9}.{T0 % 10**9:09d})")
    assert fields["Status"] == "complete"
    assert "Topic: /cnc/joint_states | Type: sensor_msgs/msg/JointState | Count: 250 | " \
           "Serialization Format: cdr" in out
    assert "Topic: /clock | Type: rosgraph_msgs/msg/Clock | Count: 0" in out
    assert "compression: zstd" in out
    info = bag_info(bag / "run_0.mcap")  # the .mcap file itself works too
    assert info.message_count == 250 and info.size_bytes == (bag / "run_0.mcap").stat().st_size
    assert {t.name: t.durability for t in info.topics}["/cnc/joint_states"] == "transient_local"


def test_cli_errors_are_one_line_and_exit_2(tmp_path, capsys, bag):
    assert cli(["bag", "info", str(tmp_path / "missing")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert cli(["bag", "play", str(bag), "--rate", "0"]) == 2  # refused before any ROS starts
    assert "rate must be > 0" in capsys.readouterr().err
    assert cli(["bag", "play", str(bag), "--clock", "-5"]) == 2
    assert "clock rate must be > 0 Hz" in capsys.readouterr().err


def test_bag_help_lists_the_verbs(capsys):
    with pytest.raises(SystemExit):
        cli(["bag", "--help"])
    out = capsys.readouterr().out
    assert all(verb in out for verb in ("info", "play", "recover"))
