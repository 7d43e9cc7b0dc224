"""The 2D occupancy grid of a scenario, rasterised from the same walls and boxes the simulator collides with, and the
map the robot is given (that grid, or the scenario's recorded map)."""
from __future__ import annotations

import math

import numpy as np

from cleanbot_models.grid import GridGeometry
from cleanbot_models.occupancy_map_file import FREE, OCCUPIED, read_occupancy_grid
from cleanbot_models.scenario import Scenario, obstacle_boxes


def occupancy_grid(
    scenario: Scenario, resolution_m: float, samples_per_axis: int = 3
) -> tuple[GridGeometry, np.ndarray]:
    """A cell is occupied when any of its sample points lies inside a footprint; cells are [row, col] = [y, x]."""
    grid = GridGeometry.covering(*scenario.floor_min, *scenario.floor_max, resolution_m)
    offsets = (np.arange(samples_per_axis) + 0.5) / samples_per_axis
    cols, rows = np.meshgrid(np.arange(grid.width), np.arange(grid.height))
    occupied = np.zeros(grid.shape, dtype=bool)
    for ox in offsets:
        for oy in offsets:
            px = grid.origin_x_m + (cols + ox) * resolution_m
            py = grid.origin_y_m + (rows + oy) * resolution_m
            for (cx, cy), (length, width, _height), yaw in obstacle_boxes(scenario):
                along = (px - cx) * math.cos(yaw) + (py - cy) * math.sin(yaw)
                across = -(px - cx) * math.sin(yaw) + (py - cy) * math.cos(yaw)
                occupied |= (np.abs(along) <= length / 2) & (np.abs(across) <= width / 2)
    return grid, np.where(occupied, OCCUPIED, FREE).astype(np.int8)


def robot_map(scenario: Scenario, resolution_m: float) -> tuple[GridGeometry, np.ndarray]:
    """The map the robot is given: the scenario's recorded map (robot_map, at its own resolution, unknown cells
    kept) when it names one, else its walls and boxes rasterised at resolution_m."""
    if scenario.robot_map is None:
        return occupancy_grid(scenario, resolution_m)
    return read_occupancy_grid(scenario.robot_map)
