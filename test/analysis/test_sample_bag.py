"""The committed sample bag, recorded by the node graph: opened by rosbags, reported, and scored
exactly like the offline pipeline run of the same toolpath and settings."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from nurbs_cnc.analysis.data import RunData
from nurbs_cnc.analysis.extract import extract_run
from nurbs_cnc.analysis.metrics import compute_metrics
from nurbs_cnc.analysis.report import ReportOptions, bag_report
from nurbs_cnc.analysis.summary import number

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "bags" / "samples" / "s_curve_xy"
PARAMS = ROOT / "config" / "params" / "fan_xy.yaml"


@pytest.fixture(scope="module")
def recorded():
    return extract_run(SAMPLE)


@pytest.fixture(scope="module")
def offline(recorded):
    from nurbs_cnc.pipeline import prepare_program, run_offline
    from nurbs_cnc.pipeline.params_file import run_config_from_params

    config = run_config_from_params(PARAMS, feedforward="velocity_acceleration")
    program = prepare_program(recorded.toolpath, config)     # the toolpath the graph's fitter published
    return program, run_offline(program, config)


def test_rosbags_reads_the_sample_as_recorded():
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([SAMPLE], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        for connection, _, raw in reader.messages(connections=[c for c in reader.connections
                                                               if c.topic == "/cnc/joint_states"]):
            reader.deserialize(raw, connection.msgtype)
    assert counts["/cnc/tool_reference"] == counts["/cnc/tool_state"] == 1424
    assert counts["/cnc/axis_effort"] == 2 * 1424


def test_sample_report_equals_the_offline_pipeline(recorded, offline, tmp_path):
    program, result = offline
    assert recorded.feed.profile.to_dict() == program.profile.to_dict()
    np.testing.assert_array_equal(recorded.axis_reference, result.axis_reference)
    np.testing.assert_array_equal(recorded.actual, result.actual)
    np.testing.assert_array_equal(recorded.effort, result.effort)
    report = bag_report(ReportOptions(bag=SAMPLE, output=tmp_path / "report"))
    assert report.status == "complete" and report.metrics.actual_source == "tool_state"
    written = json.loads(report.metrics_path.read_text())
    for key, value in result.metrics.items():
        if key in written:
            assert written[key] == value, key
    direct = compute_metrics(RunData.from_offline(result, program))
    text = report.summary_path.read_text()
    for axis in ("x", "y"):
        assert f"| {axis} | {number(direct.base['axis_tracking_error'][axis]['max'])} |" in text
    assert f"max {number(direct.base['contour_error_eq_4_95_mm_max'])} mm" in text
    assert report.metrics.violations == direct.violations == ()
    assert 0.2 < report.metrics.realtime.factor < 100       # a wall-clock run, however loaded the machine was
    assert all(p.stat().st_size > 10_000 for p in report.figures.values())
