"""``nurbs-cnc schedule``: writes a loadable feed-profile document; user errors are one line, exit 2."""
from __future__ import annotations

import json

import numpy as np
import pytest

from nurbs_cnc.cli.main import main
from nurbs_cnc.examples import build
from nurbs_cnc.io.feed_document import FeedDocument


@pytest.fixture(scope="module")
def toolpath(tmp_path_factory):
    path = tmp_path_factory.mktemp("schedule") / "extreme_knot.json"
    build("extreme_knot").to_file(path)
    return path


def test_schedule_writes_document_and_json_summary(toolpath, tmp_path, capsys):
    out = tmp_path / "feed.json"
    code = main(["schedule", str(toolpath), "--machine", "xy_table", "-o", str(out), "--vmax", "150",
                 "--chord-error", "0.001", "--kstar", "2", "--profile", "smooth", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    document = FeedDocument.from_file(out)
    assert document.profile.shape == "smooth" and document.status == "ok"
    assert document.duration == summary["duration"] and document.length == pytest.approx(247.1732, abs=1e-4)
    assert document.limits["V_max"] == 150.0 and document.limits["A_max"] == 9810.0 / 2     # default: half of x
    assert document.source == {"id": "extreme_knot", "toolpath": str(toolpath), "machine": "xy_table"}
    t = np.linspace(0.0, document.duration, 5001)
    assert document.profile.f(t).max() <= 150.0 * (1 + 1e-12)


def test_schedule_human_output_and_thesis_curve(toolpath, tmp_path, capsys):
    out = tmp_path / "feed.json"
    assert main(["schedule", str(toolpath), "-m", "xy_table", "-o", str(out), "--thesis-curve"]) == 0
    text = capsys.readouterr().out
    assert "cycle time" in text and "status ok" in text
    assert FeedDocument.from_file(out).limits["scales"] == [1.0]


@pytest.mark.parametrize("extra,message", [
    (["--amax", "20000"], "axis 'x'"),
    (["--vmax", "-5"], "V_max must be finite and > 0"),
    (["--machine", "nonexistent"], "unknown machine"),
])
def test_schedule_user_errors(toolpath, tmp_path, capsys, extra, message):
    args = ["schedule", str(toolpath), "--machine", "xy_table", "-o", str(tmp_path / "feed.json")] + extra
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("nurbs-cnc schedule: error:") and message in err and err.count("\n") == 1
    assert not (tmp_path / "feed.json").exists()


def test_schedule_missing_toolpath(tmp_path, capsys):
    assert main(["schedule", str(tmp_path / "none.json"), "-m", "xy_table", "-o", str(tmp_path / "f.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
