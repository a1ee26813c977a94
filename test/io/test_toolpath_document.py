"""The JSON toolpath document: schema, exact round trip, rejection of bad documents, atomic writes."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.geometry import DoubleSpline, NurbsCurve, arc_length
from nurbs_cnc.io.toolpath_document import FORMAT, VERSION, ToolpathDocument

@pytest.fixture
def rng():
    return np.random.default_rng(314)


@pytest.fixture
def extreme_knot_curve():
    from nurbs_cnc.examples import extreme_knot

    return extreme_knot.curve()


SCHEMA_KEYS = ["format", "version", "units", "degree", "knots", "weights", "tool_tip", "tool_axis_top",
               "tool_axis_length", "closed", "length", "arc_length", "fit_report", "feed_correction",
               "source", "extra"]


def _five_axis(rng, n=9, p=3):
    U = np.concatenate([np.zeros(p + 1), np.sort(rng.uniform(0, 1, n - p - 1)), np.ones(p + 1)])
    tip = rng.normal(scale=100.0, size=(n, 3))
    # Awkward floats: not representable in few digits, tiny, huge, negative zero.
    tip[0] = [0.1 + 0.2, 1e-300, -0.0]
    tip[1] = [1 / 3, 2.0**-1074, 1.7976931348623157e308 / 1e300]
    w = rng.uniform(0.5, 2.0, n)
    top = tip + 25.0 * np.array([0.0, 0.0, 1.0]) + rng.normal(scale=0.5, size=(n, 3))
    return DoubleSpline(NurbsCurve(tip, U, p, w), NurbsCurve(top, U, p, w))


def _doc(rng, **kwargs):
    spline = _five_axis(rng)
    kwargs.setdefault("source", {"id": "random", "seed": 1})
    return ToolpathDocument.from_spline(spline, tool_axis_length=25.0, **kwargs)


def test_schema_keys_and_header(rng):
    data = json.loads(_doc(rng).to_json())
    assert list(data) == SCHEMA_KEYS
    assert data["format"] == FORMAT == "nurbs_cnc.toolpath" and data["version"] == VERSION == 1
    assert data["units"] == {"length": "mm", "angle": "rad"}
    assert len(data["tool_tip"][0]) == 3 and data["arc_length"] is None


def test_floats_round_trip_bit_for_bit(rng):
    doc = _doc(rng, fit_report={"max_error_mm": 0.1 + 0.2, "iterations": 17, "per_point": [1e-17, 3.0]})
    doc = doc.with_arc_length(1e-6)
    back = ToolpathDocument.from_json(doc.to_json())
    for name in ("knots", "tool_tip", "weights", "tool_axis_top"):
        a, b = getattr(doc, name), getattr(back, name)
        assert a.tobytes() == b.tobytes(), name
    for name in ("u", "s", "span_s", "span_u"):
        assert getattr(doc.arc_length, name).tobytes() == getattr(back.arc_length, name).tobytes(), name
    assert back.length == doc.length and back.arc_length.eps == doc.arc_length.eps
    assert back.fit_report == doc.fit_report
    assert np.signbit(back.tool_tip[0, 2])  # -0.0 survives
    assert back.to_json() == doc.to_json()
    u = np.linspace(0, 1, 50)
    np.testing.assert_array_equal(back.spline().orientation(u, 3), doc.spline().orientation(u, 3))


def test_two_dimensional_non_rational_document():
    curve = NurbsCurve([[0, 0], [1, 2], [3, 3], [4, 0]], [0, 0, 0, 0.5, 1, 1, 1], 2)
    doc = ToolpathDocument.from_spline(DoubleSpline(curve), source="xy")
    data = json.loads(doc.to_json())
    assert data["weights"] is None and data["tool_axis_top"] is None
    assert data["tool_tip"][1] == [1.0, 2.0] and data["source"] == {"id": "xy"}
    assert not ToolpathDocument.from_json(doc.to_json()).spline().has_orientation


def test_arc_length_section(extreme_knot_table):
    doc, table = extreme_knot_table
    data = json.loads(doc.to_json())
    assert set(data["arc_length"]) == {"eps", "u", "s", "span_s"}
    assert data["length"] == table.length
    assert len(data["arc_length"]["span_s"]) == 10
    bad = dict(data, arc_length=dict(data["arc_length"], span_s=data["arc_length"]["span_s"][:-1]))
    with pytest.raises(InputError, match=r"'span_s' has 9 entries; expected 10"):
        ToolpathDocument.from_dict(bad)
    bad = dict(data, arc_length=dict(data["arc_length"], u=data["arc_length"]["u"][::-1]))
    with pytest.raises(InputError, match=r"'u' must be increasing"):
        ToolpathDocument.from_dict(bad)


@pytest.fixture
def extreme_knot_table(extreme_knot_curve):
    table = arc_length(extreme_knot_curve, 1e-6)
    return ToolpathDocument.from_spline(DoubleSpline(extreme_knot_curve), source="ek", arc_length=table), table


def test_nan_and_inf_are_rejected_both_ways(rng):
    with pytest.raises(InputError, match=r"fit_report.errors\[1\] is not finite"):
        _doc(rng, fit_report={"errors": [0.1, float("nan")]})
    text = _doc(rng).to_json()
    with pytest.raises(InputError, match="NaN is not valid"):
        ToolpathDocument.from_json(text.replace('"tool_axis_length": 25.0', '"tool_axis_length": NaN'))
    with pytest.raises(InputError, match="Infinity is not valid"):
        ToolpathDocument.from_json(text.replace('"extra": {}', '"extra": {"x": -Infinity}'))
    # 1e999 parses to inf: caught by the array validation, naming the control point.
    data = json.loads(text)
    data["tool_tip"][2][1] = "PLACEHOLDER"
    overflow = json.dumps(data).replace('"PLACEHOLDER"', "1e999")
    with pytest.raises(InputError, match=r"tool_tip spline: control_points\[2, 1\] = inf is not finite"):
        ToolpathDocument.from_json(overflow)


def test_unknown_version_format_units_and_keys(rng):
    data = json.loads(_doc(rng).to_json())
    with pytest.raises(InputError, match=r"unsupported toolpath document version 2; this nurbs_cnc reads version 1"):
        ToolpathDocument.from_dict(dict(data, version=2))
    with pytest.raises(InputError, match=r"format = 'nurbs_cnc.feed_profile', expected 'nurbs_cnc.toolpath'"):
        ToolpathDocument.from_dict(dict(data, format="nurbs_cnc.feed_profile"))
    with pytest.raises(InputError, match=r"units .* are not supported"):
        ToolpathDocument.from_dict(dict(data, units={"length": "inch", "angle": "rad"}))
    with pytest.raises(InputError, match=r"unknown key\(s\) 'colour'"):
        ToolpathDocument.from_dict(dict(data, colour="red"))
    del data["knots"]
    with pytest.raises(InputError, match=r"missing required key 'knots'"):
        ToolpathDocument.from_dict(data)
    with pytest.raises(InputError, match="not valid JSON"):
        ToolpathDocument.from_json("{not json")


def test_bad_content_names_the_item(rng):
    data = json.loads(_doc(rng).to_json())
    with pytest.raises(InputError, match=r"tool_tip spline: weights\[0\] = -1.0 must be finite and > 0"):
        ToolpathDocument.from_dict(dict(data, weights=[-1.0] + data["weights"][1:]))
    with pytest.raises(InputError, match=r"tool_axis_top spline: control_points must have shape"):
        ToolpathDocument.from_dict(dict(data, tool_axis_top=[1, 2, 3]))
    with pytest.raises(InputError, match=r"tool_tip spline: knot vector has 12 knots; expected n \+ p \+ 2 = 13"):
        ToolpathDocument.from_dict(dict(data, knots=data["knots"][1:]))
    with pytest.raises(InputError, match=r"tool_axis_length = -1.0 must be > 0"):
        ToolpathDocument.from_dict(dict(data, tool_axis_length=-1.0))
    with pytest.raises(InputError, match=r"closed must be true or false"):
        ToolpathDocument.from_dict(dict(data, closed="yes"))
    with pytest.raises(InputError, match=r"source must be an object with a non-empty string 'id'"):
        ToolpathDocument.from_dict(dict(data, source={"name": "x"}))
    with pytest.raises(InputError, match=r"degree must be an integer"):
        ToolpathDocument.from_dict(dict(data, degree=3.0))
    two_d_tip = [row[:2] for row in data["tool_tip"]]
    with pytest.raises(InputError, match=r"needs 3-D splines; tool_tip is 2-D"):
        ToolpathDocument.from_dict(dict(data, tool_tip=two_d_tip))


def test_from_spline_rejects_different_weights(rng):
    spline = _five_axis(rng)
    top = NurbsCurve(spline.tool_axis_top.control_points, spline.knots, spline.degree)
    with pytest.raises(InputError, match="weights differ"):
        ToolpathDocument.from_spline(DoubleSpline(spline.tool_tip, top), source="x")


def test_numpy_values_in_opaque_sections_become_json(rng):
    doc = _doc(rng, fit_report={"n": np.int64(33), "errors": np.array([0.5, 0.25]), "ok": np.bool_(True)})
    assert doc.fit_report == {"n": 33, "errors": [0.5, 0.25], "ok": True}
    json.loads(doc.to_json())


def test_file_round_trip_and_atomic_write(rng, tmp_path, monkeypatch):
    path = tmp_path / "path.json"
    doc = _doc(rng)
    assert doc.to_file(path) == path
    assert ToolpathDocument.from_file(path).to_json() == doc.to_json()
    before = path.read_bytes()
    # A failure at the rename leaves the previous file intact and no temporary file behind.
    other = _doc(np.random.default_rng(7))

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        other.to_file(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["path.json"]
    with pytest.raises(InputError, match="does not exist"):
        doc.to_file(tmp_path / "missing_dir" / "x.json")


def test_from_file_errors(tmp_path):
    with pytest.raises(InputError, match=r"toolpath file '.*nope.json' does not exist"):
        ToolpathDocument.from_file(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "nurbs_cnc.toolpath", "version": 9}')
    with pytest.raises(InputError, match=r"bad.json: unsupported toolpath document version 9"):
        ToolpathDocument.from_file(bad)


def test_document_is_immutable(rng):
    doc = _doc(rng)
    with pytest.raises(AttributeError):
        doc.degree = 4
    with pytest.raises(ValueError):
        doc.knots[0] = 1.0
