"""Fixtures of the ROS tests."""
from __future__ import annotations

import pytest


@pytest.fixture
def context():
    """An rclpy Context of its own, initialised through the environment module (the project's
    DDS profile and domain), shut down after the test."""
    from rclpy.context import Context

    from nurbs_cnc.ros import environment

    ctx = Context()
    environment.init(args=[], context=ctx)
    yield ctx
    ctx.try_shutdown()
