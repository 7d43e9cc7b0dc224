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


def dirt_map_to_msg(dirt_map: PoissonDirtMap, now_s: float, start_s: float, frame_id: str) -> DirtMap:
    g = dirt_map.grid
    msg = DirtMap()
    msg.header.stamp = s_to_stamp(now_s)
    msg.header.frame_id = frame_id
    msg.info = MapMetaData(resolution=float(g.resolution_m), width=g.width, height=g.height)
    msg.info.map_load_time = s_to_stamp(start_s)
    msg.info.origin.position.x = float(g.origin_x_m)
    msg.info.origin.position.y = float(g.origin_y_m)
    msg.info.origin.orientation.w = 1.0
    msg.rate_per_s = dirt_map.rate_per_s().astype(np.float32).ravel()
    msg.expected_dirt = dirt_map.expected_dirt(now_s, start_s).astype(np.float32).ravel()
    msg.last_cleaned = [Time() if not np.isfinite(t) else s_to_stamp(float(t)) for t in dirt_map.last_cleaned_s.ravel()]
    return msg
