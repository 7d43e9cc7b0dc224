"""The area the cleaning unit passes over between two poses (thesis Sec. 7.2.1, Figure 7.3).

The unit is a rectangle of `width_m` across the direction of travel and `depth_m` along it, centred at
`offset_m` ahead of the robot centre. Moving from pose a to pose b it sweeps the union of the rectangles
along the straight segment; each cell's covered fraction F_i is estimated by unweighted area sampling.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cleanbot_models.grid import GridGeometry


@dataclass(frozen=True)
class CleaningUnit:
    width_m: float = 0.30
    depth_m: float = 0.05
    offset_m: float = 0.0

    def __post_init__(self):
        if self.width_m <= 0 or self.depth_m <= 0:
            raise ValueError(f"cleaning unit must have positive width and depth, got {self.width_m} x {self.depth_m}")


def covered_fraction(grid: GridGeometry, unit: CleaningUnit, poses, samples_per_axis: int = 4,
                     newly_covered: bool = False):
    """F_i(x_{t-1}, x_t) of Eq. 7.4 for every cell: the fraction of the cell the unit passed over.

    poses is a sequence of (x, y, yaw), at least two: the unit sweeps each straight segment between
    consecutive poses, and a point counts once however many segments pass it. With newly_covered, the area
    under the unit at the start of each segment is left out: it was passed over in the step before, and a
    speck passes under the unit once per pass however finely the motion is sampled (the actuator model).
    Returns (rows, cols, fractions) of the cells with a non-zero fraction.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(poses) < 2:
        raise ValueError("covered_fraction needs at least two poses")
    if not np.isfinite(poses).all():
        raise ValueError("covered_fraction got a non-finite pose")
    # Centre of the unit at every pose.
    centres = poses[:, :2] + unit.offset_m * np.stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])], axis=1)

    # Cells that can be touched: the bounding box of all rectangles.
    half_diag = 0.5 * np.hypot(unit.width_m, unit.depth_m)
    lo = centres.min(axis=0) - half_diag
    hi = centres.max(axis=0) + half_diag
    r0, c0 = grid.cell_of(lo[0], lo[1])
    r1, c1 = grid.cell_of(hi[0], hi[1])
    r0, c0 = max(int(r0), 0), max(int(c0), 0)
    r1, c1 = min(int(r1), grid.height - 1), min(int(c1), grid.width - 1)
    if r1 < r0 or c1 < c0:
        return np.empty(0, int), np.empty(0, int), np.empty(0)

    rows, cols = np.mgrid[r0:r1 + 1, c0:c1 + 1]
    offsets = (np.arange(samples_per_axis) + 0.5) / samples_per_axis
    # Sample points of every candidate cell: shape (cells, samples^2, 2).
    sx = grid.origin_x_m + (cols.reshape(-1, 1, 1) + offsets.reshape(1, 1, -1)) * grid.resolution_m
    sy = grid.origin_y_m + (rows.reshape(-1, 1, 1) + offsets.reshape(1, -1, 1)) * grid.resolution_m
    points = np.stack(np.broadcast_arrays(sx, sy), axis=-1).reshape(rows.size, -1, 2)

    inside = np.zeros(points.shape[:2], dtype=bool)
    for k in range(len(poses) - 1):
        yaw0 = poses[k, 2]
        turn = float(np.arctan2(np.sin(poses[k + 1, 2] - yaw0), np.cos(poses[k + 1, 2] - yaw0)))
        # A turning unit sweeps a fan: the step is cut into parts whose rotation moves the unit's corners by at
        # most half its depth, so that the parts' rectangles overlap (one rectangle at the step's mean heading
        # missed the fan between it and the end heading, and the next step's start rectangle excluded that part
        # as already covered: a turn on the spot swept about half the cells it passes over).
        parts = max(1, int(np.ceil(abs(turn) * half_diag / (0.5 * unit.depth_m))))
        swept = np.zeros(points.shape[:2], dtype=bool)
        for j in range(parts):
            a, b = j / parts, (j + 1) / parts
            start = centres[k] + a * (centres[k + 1] - centres[k])
            end = centres[k] + b * (centres[k + 1] - centres[k])
            yaw = yaw0 + 0.5 * (a + b) * turn          # a part keeps its mean heading
            heading = np.array([np.cos(yaw), np.sin(yaw)])
            across = np.array([-heading[1], heading[0]])
            rel = points - start
            along = rel @ heading
            lateral = rel @ across
            travel = float((end - start) @ heading)
            # Swept: within half the width across the travel direction, and along it between the start
            # rectangle's back edge and the end rectangle's front edge.
            swept |= (np.abs(lateral) <= 0.5 * unit.width_m) & (along >= min(0.0, travel) - 0.5 * unit.depth_m) & (
                along <= max(0.0, travel) + 0.5 * unit.depth_m)
        swept |= _under_unit(points, centres[k + 1], poses[k + 1, 2], unit)   # the step ends under the unit
        if newly_covered:
            swept &= ~_under_unit(points, centres[k], yaw0, unit)
        inside |= swept
    fractions = inside.mean(axis=1)
    keep = fractions > 0
    return rows.ravel()[keep], cols.ravel()[keep], fractions[keep]


def _under_unit(points: np.ndarray, centre: np.ndarray, yaw: float, unit: CleaningUnit) -> np.ndarray:
    """Which points lie under the unit's rectangle at one pose."""
    rel = points - centre
    along = rel @ np.array([np.cos(yaw), np.sin(yaw)])
    lateral = rel @ np.array([-np.sin(yaw), np.cos(yaw)])
    return (np.abs(lateral) <= 0.5 * unit.width_m) & (np.abs(along) <= 0.5 * unit.depth_m)


def cells_under_unit(grid: GridGeometry, unit: CleaningUnit, poses, rows, cols) -> np.ndarray:
    """(K, n): whether the unit's rectangle at each of the K robot poses (x, y, yaw) overlaps each of the n cells,
    exactly (the separating axis test of a rectangle and a square; touching counts as over). This ends a pass of
    the dirt actuator (dirt_actuator.pass_over): a cell's pass lasts while the unit is over any part of it. Area
    samples would miss the strip between a cell's edge and its first row of samples: a unit turning on the spot
    with its centre just beside a cell would leave it and come back to it in the samples, a new pass and its specks
    offered again, while the unit never left it."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    rows, cols = np.asarray(rows).ravel(), np.asarray(cols).ravel()
    half = 0.5 * grid.resolution_m
    cx = grid.origin_x_m + (cols + 0.5) * grid.resolution_m          # (n,)
    cy = grid.origin_y_m + (rows + 0.5) * grid.resolution_m
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])              # (K, 1)
    ux = poses[:, 0:1] + unit.offset_m * c                           # the unit's centre
    uy = poses[:, 1:2] + unit.offset_m * s
    dx, dy = cx[None, :] - ux, cy[None, :] - uy                      # (K, n)
    depth, width = 0.5 * unit.depth_m, 0.5 * unit.width_m
    ac, as_ = np.abs(c), np.abs(s)
    separated = (np.abs(dx) > half + depth * ac + width * as_) | (np.abs(dy) > half + depth * as_ + width * ac) | (
        np.abs(dx * c + dy * s) > depth + half * (ac + as_)) | (np.abs(-dx * s + dy * c) > width + half * (ac + as_))
    return ~separated
