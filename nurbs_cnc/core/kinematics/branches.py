"""The branches of the table-tilting A/C inverse kinematics (Sec. 4.3): a tool axis off the C
axis is reached with A > 0 or with A < 0 (C turned by pi). ``positive`` and ``negative`` fix the
sign of A; ``auto`` takes the branch nearest the previous pose. The thesis' spiral runs on A <= 0.

Light on purpose (no numpy): the run setting ``branch`` takes its choices from here.
"""
from __future__ import annotations

__all__ = ["BRANCHES"]

BRANCHES = ("auto", "positive", "negative")
