"""Angles: the one wrapping of a planar angle for every cleanbot package."""
from __future__ import annotations

import math


def wrap_angle(angle: float) -> float:
    """The angle in (-pi, pi], the same direction (REP-103 yaw, a continuous joint's angle)."""
    return math.atan2(math.sin(angle), math.cos(angle))
