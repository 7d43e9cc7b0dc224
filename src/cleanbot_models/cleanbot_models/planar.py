"""Planar poses (x, y, yaw) on the floor: the one angle wrap and the yaw <-> quaternion conversions of cleanbot.

Quaternions are (x, y, z, w) as in geometry_msgs; functions that take a message read its fields by name, so this
module needs no ROS package.
"""
from __future__ import annotations

import math

import numpy as np


def wrap_angle(angle: float) -> float:
    """The angle in (-pi, pi], the same direction (REP-103 yaw, a continuous joint's angle)."""
    return math.atan2(math.sin(angle), math.cos(angle))


def wrap_angles(angles) -> np.ndarray:
    """wrap_angle element-wise, for arrays: every angle in [-pi, pi)."""
    return (np.asarray(angles, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def yaw_of_quaternion(x: float, y: float, z: float, w: float) -> float:
    """The rotation about z of a unit quaternion (REP-103 yaw); roll and pitch are ignored."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_of_yaw(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation by yaw about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def pose_to_xy_yaw(pose) -> tuple[float, float, float]:
    """(x, y, yaw) of a geometry_msgs/Pose (or anything with .position and .orientation) on the floor plane."""
    q = pose.orientation
    return float(pose.position.x), float(pose.position.y), yaw_of_quaternion(q.x, q.y, q.z, q.w)
