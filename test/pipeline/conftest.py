from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from toolpaths import FAN_CONFIG, SPIRAL_CONFIG, fan_document, spiral_document  # noqa: E402

from nurbs_cnc.pipeline import prepare_program  # noqa: E402


@pytest.fixture(scope="session")
def spiral_program():
    return prepare_program(spiral_document(), SPIRAL_CONFIG)


@pytest.fixture(scope="session")
def fan_program():
    return prepare_program(fan_document(), FAN_CONFIG)
