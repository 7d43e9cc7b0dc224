"""Geometry of a regular floor grid (the tessellation of thesis ch. 6): cell size, origin, index <-> metres."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridGeometry:
    """width x height cells of resolution_m, cell (0, 0) starting at (origin_x_m, origin_y_m) in the map frame.

    Arrays over the grid are indexed [row, column] = [y, x], as nav_msgs/OccupancyGrid stores them.
    """
    resolution_m: float
    width: int
    height: int
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0

    def __post_init__(self):
        if not (self.resolution_m > 0 and np.isfinite(self.resolution_m)):
            raise ValueError(f"grid resolution must be a positive number of metres, got {self.resolution_m}")
        if self.width < 1 or self.height < 1:
            raise ValueError(f"grid must have at least one cell, got {self.width} x {self.height}")

    @classmethod
    def covering(cls, min_x: float, min_y: float, max_x: float, max_y: float, resolution_m: float) -> GridGeometry:
        """The smallest grid of this resolution that covers the rectangle."""
        width = max(1, int(np.ceil((max_x - min_x) / resolution_m - 1e-9)))
        height = max(1, int(np.ceil((max_y - min_y) / resolution_m - 1e-9)))
        return cls(resolution_m, width, height, min_x, min_y)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    def cell_of(self, x_m, y_m):
        """(row, column) of the cells containing the points; may lie outside the grid (see contains)."""
        col = np.floor((np.asarray(x_m) - self.origin_x_m) / self.resolution_m).astype(int)
        row = np.floor((np.asarray(y_m) - self.origin_y_m) / self.resolution_m).astype(int)
        return row, col

    def contains(self, row, col):
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.height) & (col >= 0) & (col < self.width)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x and y of every cell centre, each of shape (height, width)."""
        xs = self.origin_x_m + (np.arange(self.width) + 0.5) * self.resolution_m
        ys = self.origin_y_m + (np.arange(self.height) + 0.5) * self.resolution_m
        return np.meshgrid(xs, ys)
