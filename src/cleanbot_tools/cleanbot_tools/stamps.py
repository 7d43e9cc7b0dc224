"""builtin_interfaces/Time <-> float seconds, the one conversion every package's convert module uses."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time


def stamp_to_s(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def s_to_stamp(seconds: float) -> Time:
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"a ROS time must be a finite, non-negative number of seconds, got {seconds}")
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)
