"""A planar range scan by ray casting (LaserScan semantics: angles counter-clockwise from the sensor's x axis)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ScanGeometry:
    beams: int = 360
    fov_rad: float = 2 * np.pi
    min_range_m: float = 0.2      # rays start outside the robot's own body
    max_range_m: float = 6.0
    noise_sd_m: float = 0.01

    def __post_init__(self):
        if self.beams < 1 or not 0 < self.fov_rad <= 2 * np.pi or not 0 <= self.min_range_m < self.max_range_m:
            raise ValueError(f"invalid scan geometry {self}")

    @property
    def angle_min(self) -> float:
        return -self.fov_rad / 2 if self.fov_rad < 2 * np.pi else -np.pi

    @property
    def angle_increment(self) -> float:
        # A full circle does not repeat its first beam at the end.
        return self.fov_rad / self.beams if self.fov_rad >= 2 * np.pi else self.fov_rad / max(self.beams - 1, 1)

    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(self.beams)

    def ray_segments(self, x: float, y: float, z: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Start and end points (beams, 3) in the world of every ray of a sensor at (x, y, z, yaw)."""
        world_angles = yaw + self.angles()
        directions = np.stack([np.cos(world_angles), np.sin(world_angles), np.zeros(self.beams)], axis=1)
        origin = np.array([x, y, z])
        return origin + self.min_range_m * directions, origin + self.max_range_m * directions

    def ranges_from_hits(self, hit_fractions: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Ranges from the hit fractions along each ray (1 = no hit -> inf), with Gaussian range noise."""
        fractions = np.asarray(hit_fractions, dtype=float)
        ranges = self.min_range_m + fractions * (self.max_range_m - self.min_range_m)
        if self.noise_sd_m > 0:
            ranges = ranges + rng.normal(0.0, self.noise_sd_m, ranges.shape)
        ranges = np.clip(ranges, self.min_range_m, None)
        ranges[fractions >= 1.0] = np.inf
        return ranges.astype(np.float32)
