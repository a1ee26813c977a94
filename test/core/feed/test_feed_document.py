"""The feed-profile document: exact round trip, version / format checks, NaN rejection, atomic write."""
from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.core.feed import ConstraintCurve, FeedLimits, FeedScheduler
from nurbs_cnc.io.feed_document import FORMAT, VERSION, FeedDocument


@pytest.fixture(scope="module")
def document() -> FeedDocument:
    s = np.linspace(0.0, 80.0, 801)
    curve = ConstraintCurve.from_feed(s, 120.0 - 60.0 * np.exp(-((s - 40.0) / 5.0) ** 2), 1000.0, 1.0e4)
    result = FeedScheduler("smooth").plan(curve)
    return FeedDocument.from_result(result, FeedLimits(120.0, 1000.0, 1e4), {"id": "gauss", "machine": "xy_table"})


def test_round_trip_is_exact(document, tmp_path):
    path = document.to_file(tmp_path / "feed.json")
    back = FeedDocument.from_file(path)
    assert back.to_dict() == document.to_dict()
    np.testing.assert_array_equal(back.profile.coefficients, document.profile.coefficients)
    np.testing.assert_array_equal(back.profile.breaks, document.profile.breaks)
    t = np.linspace(0.0, document.duration, 2001)
    np.testing.assert_array_equal(back.profile.evaluate(t, 3), document.profile.evaluate(t, 3))
    raw = json.loads(path.read_text())
    assert raw["format"] == FORMAT and raw["version"] == VERSION and raw["units"] == {"length": "mm", "time": "s"}
    assert raw["duration"] == document.duration and raw["status"] == "ok"
    assert raw["schedule"]["plateaus"] >= 2 and raw["source"]["id"] == "gauss"
    from nurbs_cnc.io.json_files import process_umask as _umask

    assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~_umask()    # not mkstemp's 0600


def test_version_and_format_are_checked(document):
    raw = document.to_dict()
    with pytest.raises(InputError, match="version 2 is not supported .*version 1"):
        FeedDocument.from_dict({**raw, "version": 2})
    with pytest.raises(InputError, match="not a feed profile document"):
        FeedDocument.from_dict({**raw, "format": "nurbs_cnc.toolpath"})
    with pytest.raises(InputError, match="duration"):
        FeedDocument.from_dict({**raw, "duration": raw["duration"] * 2})
    with pytest.raises(InputError, match="units"):
        FeedDocument.from_dict({**raw, "units": {"length": "in", "time": "s"}})


def test_nan_and_inf_are_rejected(document):
    text = document.to_json()
    with pytest.raises(InputError, match="NaN"):
        FeedDocument.from_json(text.replace(f'"length": {document.length!r}', '"length": NaN', 1))
    with pytest.raises(InputError, match="extra.bad"):
        FeedDocument(document.profile, extra={"bad": float("inf")}).to_json()
    with pytest.raises(InputError, match="not valid JSON"):
        FeedDocument.from_json("{")


def test_atomic_write_leaves_previous_file(document, tmp_path, monkeypatch):
    path = tmp_path / "feed.json"
    document.to_file(path)
    before = path.read_bytes()
    broken = FeedDocument(document.profile, extra={"bad": float("nan")})
    with pytest.raises(InputError):
        broken.to_file(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["feed.json"]
    # A failure after the temporary file is written (here: the rename) removes it.
    def fail(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        document.to_file(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["feed.json"]
    with pytest.raises(InputError, match="does not exist"):
        document.to_file(tmp_path / "missing" / "feed.json")
    with pytest.raises(InputError, match="does not exist"):
        FeedDocument.from_file(tmp_path / "absent.json")
