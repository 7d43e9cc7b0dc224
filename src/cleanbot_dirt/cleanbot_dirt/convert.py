"""Messages <-> core types for cleanbot_dirt (the only module of the package that knows message types)."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_models.grid import GridGeometry
from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_msgs.msg import DirtMap
from cleanbot_tools.grid_messages import dirt_grid_msg, occupancy_grid_msg
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s


def dirt_map_to_msg(dirt_map: PoissonDirtMap, now_s: float, start_s: float, frame_id: str) -> DirtMap:
    return dirt_grid_msg(dirt_map.grid, dirt_map.rate_per_s(), dirt_map.expected_dirt(now_s, start_s),
                         dirt_map.last_cleaned_s, now_s, start_s, frame_id)


def particles_to_xy_yaw(msg) -> np.ndarray:
    """(K, 3) x, y, yaw of a geometry_msgs/PoseArray's poses (a localiser's particles) on the floor plane."""
    return np.array([pose_to_xy_yaw(pose) for pose in msg.poses], float).reshape(-1, 3)


def dirt_view_cells(expected_dirt: np.ndarray, seen: np.ndarray, max_dirt: float) -> np.ndarray:
    """The dirt map as OccupancyGrid values: expected dirt scaled to 0..100 by max_dirt (saturating above it;
    0: by the largest expected dirt of the seen cells), -1 where the unit never passed."""
    expected = np.asarray(expected_dirt, float)
    scale = max_dirt if max_dirt > 0 else float(expected[seen].max(initial=0.0))
    cells = np.zeros(expected.shape) if scale <= 0 else np.clip(np.rint(100.0 * expected / scale), 0, 100)
    return np.where(seen, cells, -1).astype(np.int8)


def dirt_view_msg(dirt_map: PoissonDirtMap, now_s: float, start_s: float, frame_id: str,
                  max_dirt: float) -> OccupancyGrid:
    """nav_msgs/OccupancyGrid of the dirt expected now (Eq. 6.3, as dirt_map_to_msg's expected_dirt), for RViz."""
    g = dirt_map.grid
    cells = dirt_view_cells(dirt_map.expected_dirt(now_s, start_s), dirt_map.seen(), max_dirt)
    return occupancy_grid_msg(cells, g.resolution_m, (g.origin_x_m, g.origin_y_m), frame_id, s_to_stamp(now_s))


# --- the cleaning planner's messages ----------------------------------------------------------------
def _geometry_of(info) -> GridGeometry:
    if info.width == 0 or info.height == 0 or not (np.isfinite(info.resolution) and info.resolution > 0):
        raise ValueError(f"a grid of {info.width}x{info.height} cells at {info.resolution} m has no cells")
    if abs(info.origin.orientation.z) > 1e-6 or abs(info.origin.orientation.x) > 1e-6 \
            or abs(info.origin.orientation.y) > 1e-6:
        raise ValueError("a rotated grid origin is not supported")
    return GridGeometry(float(info.resolution), int(info.width), int(info.height), float(info.origin.position.x),
                        float(info.origin.position.y))


def occupancy_from_msg(msg: OccupancyGrid) -> tuple[np.ndarray, GridGeometry]:
    """(cells [row, col], geometry) of a nav_msgs/OccupancyGrid; ValueError for an empty or inconsistent one."""
    geometry = _geometry_of(msg.info)
    if len(msg.data) != geometry.width * geometry.height:
        raise ValueError(f"a map of {geometry.width}x{geometry.height} cells has {len(msg.data)} values")
    return np.asarray(msg.data, np.int8).reshape(geometry.shape), geometry


def dirt_arrays_from_msg(msg: DirtMap) -> tuple[GridGeometry, np.ndarray, np.ndarray, float]:
    """(geometry, expected dirt, rate per s, stamp s) of a cleanbot_msgs/DirtMap."""
    geometry = _geometry_of(msg.info)
    cells = geometry.width * geometry.height
    if len(msg.expected_dirt) != cells or len(msg.rate_per_s) != cells:
        raise ValueError(f"a dirt map of {cells} cells has {len(msg.expected_dirt)} expected values and "
                         f"{len(msg.rate_per_s)} rates")
    expected = np.asarray(msg.expected_dirt, float).reshape(geometry.shape)
    rate = np.asarray(msg.rate_per_s, float).reshape(geometry.shape)
    if not (np.isfinite(expected).all() and np.isfinite(rate).all()) or (expected < 0).any() or (rate < 0).any():
        raise ValueError("a dirt map with negative or non-finite values")
    return geometry, expected, rate, stamp_to_s(msg.header.stamp)


def weighted_regions_from_msgs(regions) -> list[tuple[float, float, float, float, float]]:
    """(min_x, min_y, max_x, max_y, weight) of each cleanbot_msgs/WeightedRegion (cleaning_plan.WeightedRegion)."""
    return [(r.min_x, r.min_y, r.max_x, r.max_y, r.weight) for r in regions]


def route_path_msg(route_xy: np.ndarray, frame_id: str, stamp) -> Path:
    """nav_msgs/Path through the route's points, each pose facing along the leg it starts."""
    msg = Path()
    msg.header.frame_id, msg.header.stamp = frame_id, stamp
    points = np.asarray(route_xy, float)
    for k, (x, y) in enumerate(points):
        ahead = points[min(k + 1, len(points) - 1)] - points[k] if k + 1 < len(points) else points[k] - points[k - 1]
        yaw = float(np.arctan2(ahead[1], ahead[0])) if np.any(ahead) else 0.0
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.z, pose.pose.orientation.w = float(np.sin(yaw / 2)), float(np.cos(yaw / 2))
        msg.poses.append(pose)
    return msg


def cells_marker_array(grid: GridGeometry, cells, frame_id: str, stamp) -> MarkerArray:
    """The chosen cells as one CUBE_LIST marker (cell-sized, flat, in visiting order from yellow to red), after a
    DELETEALL so that RViz drops the previous plan's cells."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id, clear.header.stamp = frame_id, stamp
    marker = Marker(ns="cleaning_cells", id=0, type=Marker.CUBE_LIST, action=Marker.ADD)
    marker.header = clear.header
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = grid.resolution_m
    marker.scale.z = 0.01
    count = max(len(cells) - 1, 1)
    for k, (row, col) in enumerate(cells):
        marker.points.append(Point(x=grid.origin_x_m + (col + 0.5) * grid.resolution_m,
                                   y=grid.origin_y_m + (row + 0.5) * grid.resolution_m, z=0.005))
        marker.colors.append(ColorRGBA(r=1.0, g=float(1.0 - k / count), b=0.0, a=0.8))
    return MarkerArray(markers=[clear, marker])
