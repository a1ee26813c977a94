"""Test-wide setup: every ROS process a test starts is confined to loopback and to a domain
id claimed for this test session only, so parallel runs never see each other."""
from __future__ import annotations

import pytest

from nurbs_cnc.ros import environment


@pytest.fixture(scope="session", autouse=True)
def ros_domain():
    """Configure this process (and, by inheritance, its children) before any rclpy use."""
    claim = environment.claim_domain_id()
    environment.configure(domain_id=claim.domain_id)
    yield claim.domain_id
    claim.release()
