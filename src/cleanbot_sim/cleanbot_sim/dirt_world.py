"""Ground-truth dirt on the simulated floor (thesis ch. 6, 7): integer specks per grid cell.

Pollution arrives in each cell as a Poisson process with the cell's own intensity (Eq. 6.1), all the time, also
while the robot drives: each cell's arrivals are drawn up to the moment they matter (before the unit passes over
the cell, and for the whole floor when the ground truth is read or the clock jumps), so a run pays for the cells
it touches, and the arrivals are those of a continuous process (Poisson increments add up). Before this the floor
got dirty only in the time advances between traversals, while the dirt map's Eq. 6.1 assumes dirt falling all the
time: with 20 minutes between traversals of 9 minutes the learned rates came out at 0.70-0.76 of the true ones,
with or without localisation uncertainty (benchmarks/dirt_learning_sim.py). The cleaning
unit removes each speck it passes with probability p_clean, binomially on the covered part of each cell
(Eq. 7.4), and the dirt sensor reports a Poisson count whose mean is the dirt removed (Eq. 7.5, 7.6).

Eq. 7.4 holds per pass of the unit over a cell (cleanbot_models.dirt_actuator, which the ch. 7 filter shares):
each cell remembers the fraction passed and the specks left behind in this pass, until the unit has left it.
"""
from __future__ import annotations

import numpy as np

from cleanbot_models.cleaning_unit import CleaningUnit, cells_under_unit, covered_fraction
from cleanbot_models.dirt_actuator import pass_over
from cleanbot_models.grid import GridGeometry
from cleanbot_models.scenario import Scenario


class DirtWorld:
    def __init__(self, grid: GridGeometry, rate_per_s: np.ndarray, p_clean: float, rng: np.random.Generator,
                 now_s: float = 0.0):
        """now_s: the simulated time the floor's pollution is drawn up to (module docstring)."""
        if rate_per_s.shape != grid.shape or (rate_per_s < 0).any():
            raise ValueError("rate map must match the grid and be non-negative")
        if not 0.0 <= p_clean <= 1.0:
            raise ValueError(f"p_clean must be in [0, 1], got {p_clean}")
        self.grid, self.rate_per_s, self.p_clean, self.rng = grid, rate_per_s, p_clean, rng
        self.dirt = np.zeros(grid.shape, dtype=np.int64)
        self.last_cleaned_s = np.full(grid.shape, np.nan)   # ground truth: when the unit last passed over a cell
        self._passed_fraction = np.zeros(grid.shape)          # of the cell, in the current pass
        self._passed_specks = np.zeros(grid.shape, dtype=np.int64)  # specks behind the unit, in the current pass
        self.polluted_s = np.full(grid.shape, float(now_s))   # each cell's arrivals are drawn up to this time

    @classmethod
    def from_scenario(cls, scenario: Scenario, p_clean: float, rng: np.random.Generator,
                      now_s: float = 0.0) -> DirtWorld:
        grid = GridGeometry.covering(*scenario.floor_min, *scenario.floor_max, scenario.dirt_cell_size_m)
        rate = np.full(grid.shape, scenario.dirt_base_rate_per_h / 3600.0)
        xs, ys = grid.cell_centres()
        for region in scenario.dirt_regions:
            inside = (
                (xs >= region.min_xy[0]) & (xs < region.max_xy[0]) & (ys >= region.min_xy[1]) & (ys < region.max_xy[1])
            )
            rate[inside] = region.rate_per_h / 3600.0
        return cls(grid, rate, p_clean, rng, now_s)

    def settle(self, now_s: float, rows=None, cols=None) -> int:
        """Eq. 6.1 up to now_s for the cells (rows, cols), or for every cell: each gains Poisson(lambda * the time
        since its arrivals were last drawn). Returns the specks added."""
        index = np.s_[:, :] if rows is None else (np.asarray(rows, int), np.asarray(cols, int))
        elapsed = np.maximum(now_s - self.polluted_s[index], 0.0)
        added = self.rng.poisson(self.rate_per_s[index] * elapsed)
        self.dirt[index] += added
        self.polluted_s[index] = np.maximum(self.polluted_s[index], now_s)
        return int(added.sum())

    def pollute(self, duration_s: float) -> int:
        """Eq. 6.1 over duration_s outside the clock (the scenario's pollution before the start): every cell gains
        Poisson(lambda * duration) specks. Returns the specks added."""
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

    def clean(self, poses, unit: CleaningUnit, stamp_s: float = np.nan) -> int:
        """Eq. 7.4: the unit moves from pose to pose; returns the specks removed (Delta d of Eq. 7.5). The cells'
        pollution is drawn up to stamp_s first (when it is given)."""
        rows, cols, fraction = covered_fraction(self.grid, unit, poses, newly_covered=True)
        removed_total = 0
        if rows.size:
            if np.isfinite(stamp_s):
                self.settle(stamp_s, rows, cols)
            removed, self.dirt[rows, cols], self._passed_specks[rows, cols], self._passed_fraction[rows, cols] = \
                pass_over(self.dirt[rows, cols], self._passed_specks[rows, cols], self._passed_fraction[rows, cols],
                          fraction, self.p_clean, self.rng)
            self.last_cleaned_s[rows, cols] = stamp_s
            removed_total = int(removed.sum())
        # Cells the unit has left: the pass is over, and their dirt may be offered again on the next one.
        in_pass_rows, in_pass_cols = np.nonzero(self._passed_fraction > 0)
        if in_pass_rows.size:
            left = ~cells_under_unit(self.grid, unit, poses[-1], in_pass_rows, in_pass_cols)[0]
            self._passed_fraction[in_pass_rows[left], in_pass_cols[left]] = 0.0
            self._passed_specks[in_pass_rows[left], in_pass_cols[left]] = 0
        return removed_total

    def sense(self, removed: int) -> int:
        """Eq. 7.6: the dirt sensor's count is Poisson with mean equal to the dirt removed."""
        return int(self.rng.poisson(removed)) if removed > 0 else 0
