"""``nurbs-cnc interpolate``: report, document feed_correction section, bad input (exit 2, one line)."""
from __future__ import annotations

import json

import pytest

from nurbs_cnc.cli.main import main
from nurbs_cnc.core.geometry.double_spline import DoubleSpline
from nurbs_cnc.io.toolpath_document import ToolpathDocument, attach_feed_correction

SPIRAL_FLAGS = ["--feed", "84", "--amax", "1000", "--jmax", "1e4"]


@pytest.fixture(scope="module")
def documents(tmp_path_factory, spiral_toolpath):
    curve, table = spiral_toolpath
    folder = tmp_path_factory.mktemp("interpolate")
    bare = ToolpathDocument.from_spline(DoubleSpline(curve), source="spiral")
    with_table = ToolpathDocument.from_spline(DoubleSpline(curve), source="spiral", arc_length=table)
    paths = {"bare": folder / "bare.json", "table": folder / "table.json", "fcp": folder / "fcp.json"}
    bare.to_file(paths["bare"])
    with_table.to_file(paths["table"])
    attach_feed_correction(with_table, 1e-10).to_file(paths["fcp"])
    return paths


def test_all_methods_as_json(documents, capsys):
    assert main(["interpolate", str(documents["table"]), "--method", "all", "--json", *SPIRAL_FLAGS]) == 0
    report = json.loads(capsys.readouterr().out)
    rows = {row["method"]: row for row in report["results"]}
    assert set(rows) == {"natural", "taylor1", "taylor2", "taylor-knots", "fcp"}
    assert report["feed_mm_s"] == 84.0 and report["samples"] > 3000
    assert rows["fcp"]["segments"] >= 2 and rows["fcp"]["eps_mse"] == 1e-12
    assert "fitted here" in rows["fcp"]["fcp_source"]
    assert rows["fcp"]["max_percent"] < 0.01
    assert rows["taylor2"]["mean_percent"] < rows["taylor1"]["mean_percent"] < rows["natural"]["mean_percent"]
    for row in rows.values():
        assert row["per_step_us"] > 0
    assert rows["fcp"]["vectorized_ns_per_sample"] > 0 and rows["taylor1"]["vectorized_ns_per_sample"] is None


def test_uses_the_documents_feed_correction_unless_eps_is_given(documents, capsys):
    assert main(["interpolate", str(documents["fcp"]), "--json", *SPIRAL_FLAGS]) == 0
    row = json.loads(capsys.readouterr().out)["results"][0]
    assert row["fcp_source"] == "document" and row["eps_mse"] == 1e-10
    assert main(["interpolate", str(documents["fcp"]), "--eps-mse", "1e-12", "--json", *SPIRAL_FLAGS]) == 0
    row = json.loads(capsys.readouterr().out)["results"][0]
    assert row["eps_mse"] == 1e-12 and "fitted here" in row["fcp_source"]


def test_text_report(documents, capsys):
    assert main(["interpolate", str(documents["table"]), "--method", "taylor2", *SPIRAL_FLAGS]) == 0
    out = capsys.readouterr().out
    assert "taylor2" in out and "per step [us]" in out and "S = 273.8" in out


@pytest.mark.parametrize("extra, message", [
    (["--feed", "0"], "--feed must be a finite number > 0"),
    (["--feed", "-5"], "--feed must be a finite number > 0"),
    (["--amax", "nan"], "--amax must be"),
    (["--eps-mse", "0"], "--eps-mse must be a finite number > 0"),
    (["--eps-mse", "1e-40"], r"too tight for this \(u, s\) table \(Sec. 4.2.2\)"),
])
def test_bad_parameters(documents, capsys, extra, message):
    assert main(["interpolate", str(documents["table"]), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("nurbs-cnc interpolate: error: ") and err.count("\n") == 1
    import re
    assert re.search(message, err)


def test_toolpath_without_its_arc_length_table(documents, capsys):
    assert main(["interpolate", str(documents["bare"])]) == 2
    assert "no arc_length table" in capsys.readouterr().err
