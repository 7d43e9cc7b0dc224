"""The likelihood-field range model on an occupancy grid (Probabilistic Robotics, Thrun et al., Table 6.3): the
measurement model of the Monte Carlo localiser (thesis ch. 6 and the joint filter of ch. 7).

A beam's end point is scored by its distance d to the nearest occupied cell: p = z_hit N(d; 0, sigma_hit) +
z_rand / z_max. Beams at or beyond the sensor's range (no return) are skipped, and an end point outside the map or
on unknown space scores z_rand / z_max only. The distances come from one Euclidean distance transform per map
(scipy.ndimage), capped at max_distance_m as nav2_amcl's laser_likelihood_max_dist caps them.

Where this differs from nav2_amcl's likelihood_field model: the beams of a scan multiply (a sum of log
likelihoods, as in the book); nav2 sums the cubes of the per-beam likelihoods, an ad-hoc rule that keeps the
weights from collapsing. Here the weights are kept in log space and normalised there (particle_filter).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cleanbot_models.grid import GridGeometry

# nav_msgs/OccupancyGrid cell values at or above this are occupied (map_server's occupied_thresh of 0.65).
OCCUPIED_AT = 65
UNKNOWN = -1


@dataclass(frozen=True)
class RangeModel:
    """The likelihood field's mixture (nav2_amcl's names): z_hit, z_rand, sigma_hit (m), the sensor's range
    (laser_max_range, m) and the largest distance kept (laser_likelihood_max_dist, m); max_beams: beams used per
    scan, evenly spaced (nav2's max_beams)."""
    z_hit: float = 0.95
    z_rand: float = 0.05
    sigma_hit: float = 0.2
    laser_max_range: float = 6.0     # the simulator's laser (config/sim.yaml)
    laser_likelihood_max_dist: float = 2.0
    max_beams: int = 60

    def __post_init__(self):
        if not (self.z_hit >= 0 and self.z_rand > 0 and math.isclose(self.z_hit + self.z_rand, 1.0)):
            raise ValueError(f"z_hit and z_rand must be non-negative, z_rand positive, and sum to 1, got "
                             f"{self.z_hit} and {self.z_rand}")
        for name in ("sigma_hit", "laser_max_range", "laser_likelihood_max_dist"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value}")
        if self.max_beams < 1:
            raise ValueError(f"max_beams must be at least 1, got {self.max_beams}")


class LikelihoodField:
    """Distances to the nearest occupied cell of one map, and the log likelihood of scans at many poses."""

    def __init__(self, occupancy: np.ndarray, geometry: GridGeometry, model: RangeModel = RangeModel()):
        occupancy = np.asarray(occupancy)
        if occupancy.shape != geometry.shape:
            raise ValueError(f"the occupancy array is {occupancy.shape}, the grid {geometry.shape}")
        self.geometry, self.model = geometry, model
        occupied = occupancy >= OCCUPIED_AT
        if occupied.any():
            cells = ndimage.distance_transform_edt(~occupied)   # cells to the nearest occupied cell's centre
            self.distance_m = np.minimum(cells * geometry.resolution_m, model.laser_likelihood_max_dist)
        else:
            self.distance_m = np.full(occupancy.shape, model.laser_likelihood_max_dist)
        self.unknown = occupancy == UNKNOWN
        rand = model.z_rand / model.laser_max_range
        hit = model.z_hit / (model.sigma_hit * math.sqrt(2 * math.pi)) * np.exp(
            -0.5 * (self.distance_m / model.sigma_hit) ** 2)
        # log p of an end point in each cell; unknown space and the outside score the random part only
        self.log_likelihood = np.where(self.unknown, math.log(rand), np.log(hit + rand))
        self.log_outside = math.log(rand)

    def beam_subset(self, count: int) -> np.ndarray:
        """Indices of at most max_beams beams of a scan of `count`, evenly spread."""
        if count <= self.model.max_beams:
            return np.arange(count)
        return np.unique(np.linspace(0, count - 1, self.model.max_beams).round().astype(int))

    def _scored_beams(self, ranges, angles) -> tuple[np.ndarray, np.ndarray]:
        """The ranges and angles of the beams a scan is scored on: the subset, those with a return."""
        ranges, angles = np.asarray(ranges, float), np.asarray(angles, float)
        keep = self.beam_subset(len(ranges))
        ranges, angles = ranges[keep], angles[keep]
        valid = np.isfinite(ranges) & (ranges > 0) & (ranges < self.model.laser_max_range)
        return ranges[valid], angles[valid]

    def scored_beam_count(self, ranges) -> int:
        """How many beams of the scan scan_log_likelihood scores (its log-likelihood per beam is the sum over
        this many)."""
        return len(self._scored_beams(ranges, np.zeros(len(ranges)))[0])

    def scan_log_likelihood(self, poses: np.ndarray, ranges: np.ndarray, angles: np.ndarray,
                            sensor_offset=(0.0, 0.0, 0.0)) -> np.ndarray:
        """log p(scan | pose) of every pose (N, 3: x, y, yaw of the robot in the map frame); ranges and angles
        (beam directions in the sensor's frame) of one scan; sensor_offset: (x, y, yaw) of the sensor on the
        robot. Beams with no return (NaN, inf, at or beyond laser_max_range, or not positive) are left out."""
        poses = np.asarray(poses, float).reshape(-1, 3)
        ranges, angles = self._scored_beams(ranges, angles)
        if len(ranges) == 0:
            return np.zeros(len(poses))
        ox, oy, oyaw = sensor_offset
        cos, sin = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        sensor_x = poses[:, 0] + cos * ox - sin * oy
        sensor_y = poses[:, 1] + sin * ox + cos * oy
        directions = poses[:, 2:3] + oyaw + angles[None, :]
        end_x = sensor_x[:, None] + ranges[None, :] * np.cos(directions)
        end_y = sensor_y[:, None] + ranges[None, :] * np.sin(directions)
        rows, cols = self.geometry.cell_of(end_x, end_y)
        inside = self.geometry.contains(rows, cols)
        scores = np.full(end_x.shape, self.log_outside)
        scores[inside] = self.log_likelihood[rows[inside], cols[inside]]
        return scores.sum(axis=1)
