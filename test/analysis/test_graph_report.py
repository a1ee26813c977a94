"""A fresh run of the node graph, recorded and reported: its report agrees with the offline
pipeline's metrics for the same inputs (the X-Y table with the fan's settings)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from nurbs_cnc.analysis.report import ReportOptions, bag_report

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "bags" / "samples" / "s_curve_xy.csv"
PARAMS = ROOT / "bags" / "samples" / "s_curve_xy.yaml"   # the fan's settings + the S-curve's fit


@pytest.mark.ros
def test_graph_run_report_agrees_with_the_offline_pipeline(tmp_path):
    from nurbs_cnc.pipeline import prepare_program, run_offline
    from nurbs_cnc.pipeline.params_file import run_config_from_params
    from nurbs_cnc.ros.launch.run import RunRequest, run_graph

    bag = tmp_path / "run"
    outcome = run_graph(RunRequest(program=str(PROGRAM), params_file=str(PARAMS), bag=str(bag),
                                   log_dir=str(tmp_path / "logs")))
    assert outcome.status == "done", outcome.summary()
    report = bag_report(ReportOptions(bag=bag, output=tmp_path / "report"))
    assert report.status == "complete", report.metrics.coverage.to_dict()
    config = run_config_from_params(PARAMS)
    from nurbs_cnc.analysis.extract import extract_run

    recorded = extract_run(bag)
    program = prepare_program(recorded.toolpath, config)       # the toolpath the fitter node published
    assert program.profile.to_dict() == recorded.feed.profile.to_dict()
    result = run_offline(program, config)
    np.testing.assert_allclose(recorded.actual, result.actual, rtol=0, atol=1e-9)
    written = json.loads(report.metrics_path.read_text())
    shared = [key for key in result.metrics if key in written]
    assert "axis_tracking_error" in shared and "limits_actual" in shared and "contour_error_eq_4_95_mm_max" in shared
    for key in shared:
        close(written[key], result.metrics[key], key)


def close(a, b, where: str) -> None:
    """Equal structure, numbers within 1e-9 (the graph's contract with the offline chain)."""
    if isinstance(b, dict):
        assert set(a) == set(b), where
        for key in b:
            close(a[key], b[key], f"{where}.{key}")
    elif isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), where
    else:
        assert a == b, where
