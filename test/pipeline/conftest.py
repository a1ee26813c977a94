from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from toolpaths import fan_document, spiral_document  # noqa: E402

from nurbs_cnc.pipeline import RunConfig, prepare_program  # noqa: E402

SPIRAL_CONFIG = RunConfig(machine="five_axis_trt", branch="negative", a_max=1000.0, j_max=1e4, settle_time=0.2)
FAN_CONFIG = RunConfig(machine="xy_table", v_max=200.0, a_max=4905.0, j_max=5e4, chord_error=0.001, k_star=2.0,
                       settle_time=0.2)


@pytest.fixture(scope="session")
def spiral_program():
    return prepare_program(spiral_document(), SPIRAL_CONFIG)


@pytest.fixture(scope="session")
def fan_program():
    return prepare_program(fan_document(), FAN_CONFIG)
