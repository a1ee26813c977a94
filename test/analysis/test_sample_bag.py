"""The committed sample bag, recorded by the node graph: opened by rosbags, and reported with
the numbers its own arrays give. (That a graph run scores like the offline pipeline is checked
on a fresh run in test_graph_report.py: a committed recording cannot follow later code changes.)"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from nurbs_cnc.analysis.extract import extract_run
from nurbs_cnc.analysis.metrics import compute_metrics
from nurbs_cnc.analysis.report import ReportOptions, bag_report
from nurbs_cnc.analysis.summary import number
from nurbs_cnc.core.kinematics import kinematics_for

SAMPLE = Path(__file__).resolve().parents[2] / "bags" / "samples" / "s_curve_xy"


@pytest.fixture(scope="module")
def recorded():
    return extract_run(SAMPLE)


def test_rosbags_reads_the_sample_as_recorded():
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([SAMPLE], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        states = [c for c in reader.connections if c.topic == "/cnc/joint_states"]
        positions = np.array([reader.deserialize(raw, c.msgtype).position for c, _, raw in reader.messages(states)])
    assert counts["/cnc/tool_reference"] == counts["/cnc/tool_state"] == 1424
    assert counts["/cnc/axis_effort"] == 2 * 1424
    # the extractor reads the same encoder positions (a re-sent first state counted once)
    data = extract_run(SAMPLE)
    np.testing.assert_array_equal(np.unique(positions, axis=0), np.unique(data.measured, axis=0))


def test_sample_is_one_consistent_run(recorded):
    assert recorded.coverage.complete and recorded.coverage.sample_fraction == 1.0
    assert recorded.actual_source == "tool_state" and recorded.machine.name == "xy_table"
    # tool_state is the forward kinematics of the actual axes; the encoders quantize them to 1 um
    pose = kinematics_for(recorded.machine).forward(recorded.actual)
    np.testing.assert_array_equal(pose.C, recorded.tool_position)
    assert np.abs(recorded.measured - recorded.actual).max() <= 0.5e-3 + 1e-12
    # the interpolator's reference follows the recorded feed profile along the recorded toolpath
    assert recorded.feed.profile.length == pytest.approx(recorded.toolpath.length, rel=1e-9)
    assert recorded.s[-1] == recorded.feed.profile.length


def test_sample_report_states_the_numbers_of_its_arrays(recorded, tmp_path):
    report = bag_report(ReportOptions(bag=SAMPLE, output=tmp_path / "report"))
    assert report.status == "complete"
    direct = compute_metrics(recorded)
    written = json.loads(report.metrics_path.read_text())
    assert written["axis_tracking_error"] == direct.base["axis_tracking_error"]
    assert written["limits_actual"] == direct.base["limits_actual"]
    text = report.summary_path.read_text()
    for axis in ("x", "y"):
        assert f"| {axis} | {number(direct.base['axis_tracking_error'][axis]['max'])} |" in text
    assert f"max {number(direct.base['contour_error_eq_4_95_mm_max'])} mm" in text
    assert direct.base["tool_tip_tracking_error_mm"]["max"] < 0.01    # feedforward: microns, not 0.1 mm
    assert 0.2 < report.metrics.realtime.factor < 100      # a wall-clock run, however loaded the machine was
    assert all(p.stat().st_size > 10_000 for p in report.figures.values())
