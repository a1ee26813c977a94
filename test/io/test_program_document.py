"""The program document (toolpath version 2): exact round trip, version 1 as one segment, bad
documents refused by name, and the CLI: fit writes it for a program, info lists its segments."""
from __future__ import annotations

import json

import numpy as np
import pytest

from nurbs_cnc.cli.main import main
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.program import BlockProgram, segment_program
from nurbs_cnc.io.program_document import ProgramDocument, load_program_document
from nurbs_cnc.io.programs import parse_program
from nurbs_cnc.io.toolpath_document import ToolpathDocument

PLATE = """G21 G90 G17 G94
T1 M6
S5000 M3
G0 X0 Y0 Z5
G1 Z-1 F120
G1 X20 F600
G3 X30 Y10 I0 J10
G1 Y30
G2 X30 Y30 I-5 J0
G0 Z5
M30
"""


@pytest.fixture
def program():
    return segment_program(parse_program(PLATE, "gcode", source="plate.nc")).program


def test_round_trip_is_exact(program, tmp_path):
    document = ProgramDocument.from_program(program, source={"id": "plate.nc"})
    text = document.to_json()
    data = json.loads(text)
    assert data["format"] == "nurbs_cnc.toolpath" and data["version"] == 2
    assert [s["kind"] for s in data["segments"]] == ["line", "line", "arc", "line", "arc", "rapid"]
    assert data["segments"][2]["weights"] is not None and data["segments"][0]["feed"] == 2.0
    again = ProgramDocument.from_json(text)
    assert again.to_json() == text
    path = document.to_file(tmp_path / "plate.json")
    loaded = load_program_document(path)
    for a, b in zip(program.segments, loaded.segments):
        np.testing.assert_array_equal(a.spline.tool_tip.control_points, b.spline.tool_tip.control_points)
        np.testing.assert_array_equal(a.table.s, b.table.s)
    assert loaded.junctions == program.junctions


def test_a_version_1_document_loads_as_one_segment():
    from nurbs_cnc import examples
    from nurbs_cnc.io.toolpath_document import attach_feed_correction

    document = attach_feed_correction(examples.build("spiral_toolpath"), 1e-12)
    program = ProgramDocument.from_dict(document.to_dict()).program
    assert len(program) == 1 and not program.junctions
    segment = program.segments[0]
    assert segment.kind == "fitted" and segment.length == pytest.approx(document.length)
    assert segment.fcp is not None and segment.spline.has_orientation


@pytest.mark.parametrize("edit,message", [
    (lambda d: d.update(version=3), "unsupported toolpath document version 3"),
    (lambda d: d.update(colour="red"), "unknown key\\(s\\) 'colour'"),
    (lambda d: d["segments"][0].update(kind="spiral"), "segments\\[0\\]: segment kind must be one of"),
    (lambda d: d["segments"][1].update(tool_tip=[[0, 0, 0], [9, 9, 9]]), "segment 1 starts .* from the end of segment 0"),
    (lambda d: d["segments"][0].pop("arc_length"), "segments\\[0\\]: a program segment needs its arc_length table"),
    (lambda d: d["junctions"].pop(), "6 segments need 5 junctions, got 4"),
    (lambda d: d["junctions"][0].update(kind="smooth"), "junctions\\[0\\]: junction kind must be one of"),
])
def test_bad_documents_are_refused_by_name(program, edit, message):
    data = ProgramDocument.from_program(program).to_dict()
    edit(data)
    with pytest.raises(InputError, match=message):
        ProgramDocument.from_dict(data)


def test_fit_writes_a_program_document_and_info_lists_its_segments(tmp_path, capsys):
    source = tmp_path / "plate.nc"
    source.write_text(PLATE)
    out = tmp_path / "plate.json"
    assert main(["fit", str(source), "-o", str(out)]) == 0
    assert "6 segments (3 lines, 2 arcs, 1 rapids)" in capsys.readouterr().err
    assert ProgramDocument.from_file(out).program.segments[2].kind == "arc"
    with pytest.raises(InputError, match="unsupported toolpath document version 2"):
        ToolpathDocument.from_file(out)      # a version-1 reader says why it cannot read a program
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "program:         6 segments (3 line, 2 arc, 1 rapid)" in text and "stop: corner of 90 deg at line 6" in text
    assert main(["info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [s["kind"] for s in info["segments"]] == ["line", "line", "arc", "line", "arc", "rapid"]
    assert info["junctions"][1]["kind"] == "tangent"


def test_a_program_that_is_one_fitted_path_stays_a_version_1_document(tmp_path, capsys):
    t = np.linspace(0, 1, 80)
    lines = [f"GOTO/{100 * x:.5f},{20 * np.sin(6 * x):.5f},0.00000" for x in t]
    source = tmp_path / "wave.apt"
    source.write_text("UNITS/MM\nFEDRAT/600\n" + "\n".join(lines) + "\nFINI\n")
    assert main(["fit", str(source), "-o", str(tmp_path / "w.json"), "--quiet"]) == 0
    document = ToolpathDocument.from_file(tmp_path / "w.json")
    assert document.fit_report["status"] == "converged" and document.feed_correction is not None


def test_program_options_on_the_command_line(tmp_path, capsys):
    source = tmp_path / "plate.nc"
    source.write_text(PLATE)
    assert main(["fit", str(source), "-o", str(tmp_path / "a.json"), "--constraint", "point:1"]) == 2
    assert "--constraint names data points of one CL path" in capsys.readouterr().err
    assert main(["fit", str(source), "-o", str(tmp_path / "a.json"), "--corner-angle", "500"]) == 2
    assert "corner_angle = 500.0 is outside" in capsys.readouterr().err
    blocks = parse_program(PLATE, "gcode", source="plate.nc")
    assert isinstance(blocks, BlockProgram) and len(blocks) == 6
