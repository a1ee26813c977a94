"""Fixtures for the analysis tests: short offline runs (X-Y S-curve, 5-axis spiral piece) and
bags of the interface contract written from them."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline

sys.path.insert(0, str(Path(__file__).parent))

from contract_bag import RunArrays, write_contract_bag  # noqa: E402

from nurbs_cnc.core.geometry import DoubleSpline, NurbsCurve  # noqa: E402
from nurbs_cnc.io.toolpath_document import ToolpathDocument  # noqa: E402
from nurbs_cnc.pipeline import RunConfig, prepare_program, run_offline  # noqa: E402

XY_CONFIG = RunConfig(machine="xy_table", v_max=150.0, a_max=4905.0, j_max=5e4, settle_time=0.05)
SPIRAL_CONFIG = RunConfig(machine="five_axis_trt", branch="negative", v_max=100.0, a_max=1000.0, j_max=1e4,
                          settle_time=0.05)


def s_curve_document() -> ToolpathDocument:
    """A planar S of about 90 mm inside the X-Y table's strokes (quintic interpolant)."""
    x = np.array([20.0, 40.0, 60.0, 80.0, 100.0])
    y = np.array([50.0, 70.0, 50.0, 30.0, 50.0])
    curve = make_interp_spline(np.linspace(0.0, 1.0, x.size), np.column_stack([x, y]), k=4)
    return ToolpathDocument.from_spline(DoubleSpline(NurbsCurve(curve.c, curve.t, 4)), source={"id": "test-s-curve"})


def spiral_piece_document(turns: float = 0.4, points: int = 25) -> ToolpathDocument:
    """A piece of the thesis' spiral (Eq. 4.96) as a double spline (tool axis length 10 mm)."""
    u = np.linspace(0.0, 2 * np.pi * turns, points)
    tip = np.column_stack([15 * np.cos(u) + 5 * np.sin(u), 15 * np.sin(u) - 5 * np.cos(u), 15 * u])
    A = -np.arccos(np.sin(u) / np.sqrt(5.0))
    C = -np.arctan(np.cos(u) / np.sqrt(5.0))
    axis = np.column_stack([np.sin(A) * np.sin(C), np.sin(A) * np.cos(C), np.cos(A)])
    lower = make_interp_spline(u, tip, k=5)
    upper = make_interp_spline(u, tip + 10.0 * axis, k=5, t=lower.t)
    spline = DoubleSpline(NurbsCurve(lower.c, lower.t, 5), NurbsCurve(upper.c[: lower.c.shape[0]], lower.t, 5))
    return ToolpathDocument.from_spline(spline, source={"id": "test-spiral-piece"}, tool_axis_length=10.0)


class OfflineRun:
    def __init__(self, document, config):
        self.config = config
        self.program = prepare_program(document, config)
        self.result = run_offline(self.program, config)
        self.arrays = RunArrays.from_offline(self.result, self.program, config)

    def bag(self, path, **kwargs):
        write_contract_bag(path, self.arrays, **kwargs)
        return path


@pytest.fixture(scope="session")
def xy_run():
    return OfflineRun(s_curve_document(), XY_CONFIG)


@pytest.fixture(scope="session")
def spiral_run():
    return OfflineRun(spiral_piece_document(), SPIRAL_CONFIG)


@pytest.fixture(scope="session")
def xy_bag(xy_run, tmp_path_factory):
    return xy_run.bag(tmp_path_factory.mktemp("bags") / "xy_run")


@pytest.fixture(scope="session")
def typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)
