"""Grids on the floor as messages: the one OccupancyGrid builder and the one DirtMap builder of cleanbot.

A grid is described by duck typing (resolution_m, width, height, origin_x_m, origin_y_m: cleanbot_models.grid's
GridGeometry), arrays are [row, column] = [y, x] as nav_msgs/OccupancyGrid stores them.
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import MapMetaData, OccupancyGrid

from cleanbot_msgs.msg import DirtMap
from cleanbot_tools.stamps import s_to_stamp


def grid_info(resolution_m: float, width: int, height: int, origin_x_m: float, origin_y_m: float) -> MapMetaData:
    """The map metadata of a grid whose cell (0, 0) starts at the origin, axes along the frame's (no rotation)."""
    info = MapMetaData(resolution=float(resolution_m), width=int(width), height=int(height))
    info.origin.position.x = float(origin_x_m)
    info.origin.position.y = float(origin_y_m)
    info.origin.orientation.w = 1.0
    return info


def occupancy_grid_msg(cells: np.ndarray, resolution_m: float, origin_xy, frame_id: str, stamp=None) -> OccupancyGrid:
    """An OccupancyGrid of cells (height x width; -1 unknown, 0 free .. 100 occupied)."""
    cells = np.asarray(cells)
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.info = grid_info(resolution_m, cells.shape[1], cells.shape[0], origin_xy[0], origin_xy[1])
    msg.data = cells.astype(np.int8).ravel().tolist()
    return msg


def dirt_grid_msg(grid, rate_per_s, expected_dirt, last_cleaned_s, now_s: float, start_s: float,
                  frame_id: str) -> DirtMap:
    """A DirtMap message of per-cell arrays (shape grid.shape; last_cleaned_s NaN where never cleaned)."""
    msg = DirtMap()
    msg.header.stamp = s_to_stamp(now_s)
    msg.header.frame_id = frame_id
    msg.info = grid_info(grid.resolution_m, grid.width, grid.height, grid.origin_x_m, grid.origin_y_m)
    msg.info.map_load_time = s_to_stamp(start_s)
    msg.rate_per_s = np.asarray(rate_per_s, dtype=np.float32).ravel()
    msg.expected_dirt = np.asarray(expected_dirt, dtype=np.float32).ravel()
    msg.last_cleaned = [
        Time() if not np.isfinite(t) else s_to_stamp(float(t)) for t in np.asarray(last_cleaned_s).ravel()
    ]
    return msg
