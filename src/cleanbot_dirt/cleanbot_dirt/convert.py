"""Messages <-> core types for cleanbot_dirt (the only module of the package that knows message types)."""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from cleanbot_msgs.msg import DirtMap
from nav_msgs.msg import MapMetaData

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_tools.stamps import s_to_stamp


def pose_to_xy_yaw(pose) -> tuple[float, float, float]:
    """(x, y, yaw) of a geometry_msgs/Pose on the floor plane."""
    q = pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return pose.position.x, pose.position.y, yaw


def dirt_grid_msg(grid, rate_per_s, expected_dirt, last_cleaned_s, now_s: float, start_s: float, frame_id: str) -> DirtMap:
    """A DirtMap message of per-cell arrays (shape grid.shape; last_cleaned_s NaN where never cleaned)."""
    msg = DirtMap()
    msg.header.stamp = s_to_stamp(now_s)
    msg.header.frame_id = frame_id
    msg.info = MapMetaData(resolution=float(grid.resolution_m), width=grid.width, height=grid.height)
    msg.info.map_load_time = s_to_stamp(start_s)
    msg.info.origin.position.x = float(grid.origin_x_m)
    msg.info.origin.position.y = float(grid.origin_y_m)
    msg.info.origin.orientation.w = 1.0
    msg.rate_per_s = np.asarray(rate_per_s, dtype=np.float32).ravel()
    msg.expected_dirt = np.asarray(expected_dirt, dtype=np.float32).ravel()
    msg.last_cleaned = [Time() if not np.isfinite(t) else s_to_stamp(float(t)) for t in np.asarray(last_cleaned_s).ravel()]
    return msg


def dirt_map_to_msg(dirt_map: PoissonDirtMap, now_s: float, start_s: float, frame_id: str) -> DirtMap:
    return dirt_grid_msg(dirt_map.grid, dirt_map.rate_per_s(), dirt_map.expected_dirt(now_s, start_s),
                         dirt_map.last_cleaned_s, now_s, start_s, frame_id)
