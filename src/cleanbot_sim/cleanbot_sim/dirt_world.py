"""Ground-truth dirt on the simulated floor (thesis ch. 6, 7): integer specks per grid cell.

Pollution arrives in each cell as a Poisson process with the cell's own intensity (Eq. 6.1). The cleaning
unit removes each speck it passes with probability p_clean, binomially on the covered part of each cell
(Eq. 7.4), and the dirt sensor reports a Poisson count whose mean is the dirt removed (Eq. 7.5, 7.6).
"""
from __future__ import annotations

import numpy as np

from cleanbot_dirt.cleaning_unit import CleaningUnit, covered_fraction
from cleanbot_dirt.grid import GridGeometry
from cleanbot_sim.scenario import Scenario


class DirtWorld:
    def __init__(self, grid: GridGeometry, rate_per_s: np.ndarray, p_clean: float, rng: np.random.Generator):
        if rate_per_s.shape != grid.shape or (rate_per_s < 0).any():
            raise ValueError("rate map must match the grid and be non-negative")
        if not 0.0 <= p_clean <= 1.0:
            raise ValueError(f"p_clean must be in [0, 1], got {p_clean}")
        self.grid, self.rate_per_s, self.p_clean, self.rng = grid, rate_per_s, p_clean, rng
        self.dirt = np.zeros(grid.shape, dtype=np.int64)

    @classmethod
    def from_scenario(cls, scenario: Scenario, p_clean: float, rng: np.random.Generator) -> "DirtWorld":
        grid = GridGeometry.covering(*scenario.floor_min, *scenario.floor_max, scenario.dirt_cell_size_m)
        rate = np.full(grid.shape, scenario.dirt_base_rate_per_h / 3600.0)
        xs, ys = grid.cell_centres()
        for region in scenario.dirt_regions:
            inside = (xs >= region.min_xy[0]) & (xs < region.max_xy[0]) & (ys >= region.min_xy[1]) & (ys < region.max_xy[1])
            rate[inside] = region.rate_per_h / 3600.0
        return cls(grid, rate, p_clean, rng)

    def pollute(self, duration_s: float) -> int:
        """Eq. 6.1: every cell gains Poisson(lambda * duration) specks. Returns the specks added."""
        if duration_s < 0:
            raise ValueError("pollution duration must be non-negative")
        added = self.rng.poisson(self.rate_per_s * duration_s)
        self.dirt += added
        return int(added.sum())

    def add(self, rows, cols, amounts) -> None:
        rows, cols, amounts = np.asarray(rows, int), np.asarray(cols, int), np.asarray(amounts, np.int64)
        if not self.grid.contains(rows, cols).all():
            raise ValueError("dirt cells outside the map")
        if (amounts < 0).any():
            raise ValueError("dirt amounts must be non-negative")
        np.add.at(self.dirt, (rows, cols), amounts)

    def clean(self, poses, unit: CleaningUnit) -> int:
        """Eq. 7.4: the unit sweeps from pose to pose; returns the specks removed (Delta d of Eq. 7.5)."""
        rows, cols, fraction = covered_fraction(self.grid, unit, poses)
        if rows.size == 0:
            return 0
        present = self.dirt[rows, cols]
        # The specks passed over: F * d, rounded stochastically so that its mean is exactly F * d.
        exposed_real = fraction * present
        exposed = np.floor(exposed_real).astype(np.int64)
        exposed += self.rng.random(exposed.shape) < (exposed_real - exposed)
        removed = self.rng.binomial(exposed, self.p_clean)
        self.dirt[rows, cols] = present - removed
        return int(removed.sum())

    def sense(self, removed: int) -> int:
        """Eq. 7.6: the dirt sensor's count is Poisson with mean equal to the dirt removed."""
        return int(self.rng.poisson(removed)) if removed > 0 else 0
