"""The steering law of the differential-drive robot: turn towards a waypoint, then drive (no ROS here).

One law for every driver of the vacuum robot: cleanbot_dirt's path follower (on a robot's estimate) and the
simulator's own tools (record_tum_bag, benchmarks/sim_speed.py, benchmarks/robot_slam.py), which may import no
algorithm package.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from cleanbot_models.planar import wrap_angle


@dataclass(frozen=True)
class FollowerGains:
    linear_speed_m_s: float = 0.3
    angular_gain: float = 2.5
    max_angular_rad_s: float = 1.5
    turn_in_place_rad: float = 0.5   # heading error above which the robot turns without driving
    tolerance_m: float = 0.05        # distance at which a pose of the path counts as reached


def follow_command(pose, waypoint, gains: FollowerGains) -> tuple[float, float, bool]:
    """(v, w, reached) that steer the robot at pose (x, y, yaw) towards waypoint (x, y)."""
    dx, dy = waypoint[0] - pose[0], waypoint[1] - pose[1]
    distance = math.hypot(dx, dy)
    if distance <= gains.tolerance_m:
        return 0.0, 0.0, True
    error = wrap_angle(math.atan2(dy, dx) - pose[2])
    w = max(-gains.max_angular_rad_s, min(gains.max_angular_rad_s, gains.angular_gain * error))
    if abs(error) > gains.turn_in_place_rad:
        return 0.0, w, False
    # Slow down on the last few centimetres so the tolerance is not overshot.
    v = min(gains.linear_speed_m_s, 1.5 * distance) * math.cos(error)
    return v, w, False
