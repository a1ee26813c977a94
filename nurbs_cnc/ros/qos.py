"""The QoS profiles of the interface contract (see README, "Topics").

* ``LATCHED`` - documents that describe a run (toolpath, feed profile, run state): reliable,
  transient-local, depth 1, like /robot_description: a node that starts late still gets them.
* ``STREAM`` - the per-sample streams (references, efforts, joint states, clock): reliable with a
  deep history, so a subscriber that lags for a moment (the recorder, a loaded core) catches up
  instead of losing samples; the lockstep itself never has more than the look-ahead window in
  flight.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# 20 s of a 1 kHz stream: a recorder that falls behind (it shares 2 cores with the graph) must
# catch up from the writer's history, since a keep-last writer drops what it no longer holds.
STREAM_DEPTH = 20000

STREAM = QoSProfile(
    depth=STREAM_DEPTH,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# /diagnostics is read by standard tools (rqt_robot_monitor, Foxglove) with default QoS.
DIAGNOSTICS = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
