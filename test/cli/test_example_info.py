"""``nurbs-cnc example`` and ``nurbs-cnc info`` end to end (in-process), and the example registry."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from nurbs_cnc import examples
from nurbs_cnc.cli.main import main
from nurbs_cnc.core.geometry import DoubleSpline, NurbsCurve
from nurbs_cnc.io.toolpath_document import ToolpathDocument

SEED_SPAN_S = [0, 49.9996, 51.9604, 75.9953, 111.6196, 135.5532, 171.1776, 195.2125, 197.1735, 247.1732]


def test_registry_discovers_extreme_knot_and_every_case_builds():
    cases = examples.available()
    assert "extreme_knot" in cases
    for name, case in cases.items():
        assert case.description and "\n" not in case.description
        built = case.build()
        assert isinstance(built, (ToolpathDocument, str)), name
    with pytest.raises(Exception, match=r"unknown example 'nope'; available: .*extreme_knot"):
        examples.get("nope")


def test_example_list(capsys):
    assert main(["example", "--list"]) == 0
    out = capsys.readouterr().out
    assert "extreme_knot" in out and "Fig. 3.25" in out


def test_example_writes_the_extreme_knot_document(tmp_path, capsys):
    path = tmp_path / "ek.json"
    assert main(["example", "extreme_knot", "-o", str(path)]) == 0
    doc = ToolpathDocument.from_file(path)
    assert doc.degree == 3 and doc.tool_tip.shape == (12, 2) and not doc.spline().has_orientation
    assert doc.length == pytest.approx(247.1732, abs=1e-4)
    np.testing.assert_allclose(doc.arc_length.span_s, SEED_SPAN_S, atol=1e-4)
    assert doc.source["id"] == "extreme_knot"
    # Without -o the same document goes to stdout.
    capsys.readouterr()
    assert main(["example", "extreme_knot"]) == 0
    assert ToolpathDocument.from_json(capsys.readouterr().out).to_json() == doc.to_json()


def test_info_text_and_spans(tmp_path, capsys):
    path = tmp_path / "ek.json"
    main(["example", "extreme_knot", "-o", str(path)])
    capsys.readouterr()
    assert main(["info", str(path), "--spans"]) == 0
    out = capsys.readouterr().out
    assert "degree 3" in out and "control points:  12" in out and "16 (10 distinct)" in out
    assert "247.173187 mm (document)" in out and "domain:          [0, 1]" in out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 9
    np.testing.assert_allclose([float(r[-1]) for r in rows], SEED_SPAN_S[1:], atol=1e-4)


def test_info_json_matches_text_facts(tmp_path, capsys):
    path = tmp_path / "ek.json"
    main(["example", "extreme_knot", "-o", str(path)])
    capsys.readouterr()
    assert main(["info", str(path), "--json", "--spans"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["degree"] == 3 and info["control_points"] == 12 and info["domain"] == [0.0, 1.0]
    assert info["closed"] is False and info["length_source"] == "document"
    assert [s["cumulative_mm"] for s in info["spans"]] == pytest.approx(SEED_SPAN_S[1:], abs=1e-4)
    assert info["knots"][4] == 0.40001


def test_info_computes_a_missing_length_and_shows_the_fit_report(tmp_path, capsys):
    R, s = 10.0, np.sqrt(0.5)
    arc = NurbsCurve([[R, 0, 0], [R, R, 0], [0, R, 0]], [0, 0, 0, 1, 1, 1], 2, [1, s, 1])
    top = NurbsCurve([[R, 0, 5], [R, R, 5], [0, R, 5]], [0, 0, 0, 1, 1, 1], 2, [1, s, 1])
    doc = ToolpathDocument.from_spline(DoubleSpline(arc, top), source="quarter",
                                       fit_report={"max_error_mm": 0.0129, "control_points": 33, "errors": [1, 2]})
    path = doc.to_file(tmp_path / "q.json")
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"{np.pi * R / 2:.6f} mm (computed" in out
    assert "max_error_mm=0.0129" in out and "control_points=33" in out and "errors" not in out
    assert "5-axis" in out


def test_user_errors_exit_2_with_one_line(tmp_path, capsys):
    assert main(["example", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("nurbs-cnc example: error: unknown example 'nope'") and err.count("\n") == 1
    assert main(["info", str(tmp_path / "missing.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "nurbs_cnc.toolpath", "version": 7}))
    assert main(["info", str(bad)]) == 2
    assert "reads version 1" in capsys.readouterr().err
    assert main(["example"]) == 2
    assert "give a case NAME" in capsys.readouterr().err


def test_command_modules_import_no_numerics():
    # `nurbs-cnc --help` must stay fast: the heavy imports live inside the handlers.
    code = ("import sys, nurbs_cnc.cli.commands.example, nurbs_cnc.cli.commands.info; "
            "print(sorted(m for m in ('numpy', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
