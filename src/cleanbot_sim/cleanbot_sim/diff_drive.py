"""Differential-drive kinematics of the vacuum robot (Roomba 560 stand-in), with velocity and acceleration limits."""
from __future__ import annotations

import math
from dataclasses import dataclass

from cleanbot_models.planar import wrap_angle


@dataclass(frozen=True)
class DiffDriveLimits:
    max_linear_m_s: float = 0.5       # Roomba 560: 500 mm/s
    max_angular_rad_s: float = 4.2    # both wheels at 0.5 m/s in opposite directions, 0.235 m apart
    max_linear_accel_m_s2: float = 1.0
    max_angular_accel_rad_s2: float = 8.0


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


def limit_velocity(command: tuple[float, float], current: tuple[float, float], limits: DiffDriveLimits,
                   dt_s: float) -> tuple[float, float]:
    """The (v, w) the robot reaches within dt from `current` towards `command` under the limits."""
    v = _clamp(command[0], limits.max_linear_m_s)
    w = _clamp(command[1], limits.max_angular_rad_s)
    v = current[0] + _clamp(v - current[0], limits.max_linear_accel_m_s2 * dt_s)
    w = current[1] + _clamp(w - current[1], limits.max_angular_accel_rad_s2 * dt_s)
    return v, w


def integrate(pose: tuple[float, float, float], v: float, w: float, dt_s: float) -> tuple[float, float, float]:
    """Exact motion on a circular arc (a straight line when w = 0) for constant (v, w) over dt."""
    x, y, theta = pose
    if abs(w) < 1e-9:
        x += v * dt_s * math.cos(theta)
        y += v * dt_s * math.sin(theta)
    else:
        radius = v / w
        x += radius * (math.sin(theta + w * dt_s) - math.sin(theta))
        y -= radius * (math.cos(theta + w * dt_s) - math.cos(theta))
    theta = wrap_angle(theta + w * dt_s)
    return x, y, theta
