"""Poisson dirt map (thesis Sec. 6.1): one homogeneous Poisson process of polluting events per grid cell.

As in Sec. 6.3.1, dirt-sensor counts are collected over one traversal of the environment, each count shared
among the cells the cleaning unit passed while it was taken; at the end of the traversal every cleaned cell
gets one sample z_i of the dirt that arrived since its previous cleaning. The rate of each cell is the
maximum-likelihood estimate of Eq. 6.6 over its samples; the dirt expected now is Eq. 6.3.

Eq. 6.6 sums over every sample a cell ever got, across traversals and across runs: a sample's interval
t_i - t_{i-1} reaches back to the cell's previous cleaning, which may lie in an earlier run. So the saved map keeps,
per cell, the sums of Eq. 6.6, the number of samples and the time of the last cleaning, and a loaded map goes on
from them: the next run's first cleaning of a cell is already a sample, as long as the next run's clock continues
the previous one's (a robot's clock does; the simulator's does with its world_state_file).
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cleanbot_models.grid import GridGeometry
from cleanbot_tools.files import atomic_write


@dataclass
class PoissonDirtMap:
    grid: GridGeometry
    # Rate given to cells whose every reading was zero, so that no cell is ever ignored (Sec. 6.1.3).
    epsilon_rate_per_s: float = 1e-6
    dirt_sum: np.ndarray = field(default=None)       # sum of z_i over the samples i >= 1 of each cell
    exposure_s: np.ndarray = field(default=None)     # sum of (t_i - t_{i-1}) over the same samples
    last_cleaned_s: np.ndarray = field(default=None)  # t of the latest pass; NaN where never cleaned
    sample_count: np.ndarray = field(default=None)   # n of Eq. 6.6: the samples z_1..z_n of each cell
    time_s: float = float("nan")                     # the latest reading observed (the map's "now" when saved)

    def __post_init__(self):
        if self.dirt_sum is None:
            self.dirt_sum = np.zeros(self.grid.shape)
        if self.exposure_s is None:
            self.exposure_s = np.zeros(self.grid.shape)
        if self.last_cleaned_s is None:
            self.last_cleaned_s = np.full(self.grid.shape, np.nan)
        if self.sample_count is None:
            self.sample_count = np.zeros(self.grid.shape, dtype=np.int64)
        for name in ("dirt_sum", "exposure_s", "last_cleaned_s", "sample_count"):
            if getattr(self, name).shape != self.grid.shape:
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, the grid {self.grid.shape}")
        self._reset_traversal()

    def observe(self, rows, cols, covered, count: float, stamp_s: float, share=None) -> None:
        """Add one dirt-sensor count to the current traversal.

        The sensor reports one total for the whole area swept since its previous reading, so the count is
        shared among the swept cells: each cell gets `share` of it (fractions summing to 1; sensor_paths.swept_share
        splits it over the particles of a localiser), by default in proportion to the covered fractions (the even
        split of Sec. 6.3.1 for one pose). covered is what the unit passed over of each cell (its expectation over
        the particles), which decides at the traversal's end whether the cell was cleaned.
        """
        rows, cols, covered = np.asarray(rows, int), np.asarray(cols, int), np.asarray(covered, float)
        if rows.size == 0:
            return
        if count < 0 or not np.isfinite(count):
            raise ValueError(f"dirt count must be a non-negative number, got {count}")
        if ((covered < 0) | (covered > 1)).any() or covered.sum() <= 0:
            raise ValueError("covered fractions must lie in [0, 1] and not all be zero")
        share = covered / covered.sum() if share is None else np.asarray(share, float)
        if share.shape != covered.shape or (share < 0).any() or not np.isclose(share.sum(), 1.0):
            raise ValueError("the shares of a count must be one per cell, non-negative and sum to 1")
        latest = np.nanmax(self.last_cleaned_s[rows, cols], initial=-np.inf)
        if stamp_s < latest:
            raise ValueError(f"dirt reading at {stamp_s:.3f} s is older than a cell's last cleaning at {latest:.3f} s")
        np.add.at(self._pending_dirt, (rows, cols), count * share)
        np.add.at(self._pending_coverage, (rows, cols), covered)
        self._pending_visit_s[rows, cols] = stamp_s
        self.time_s = stamp_s if not np.isfinite(self.time_s) else max(self.time_s, stamp_s)

    def end_traversal(self, min_coverage: float = 0.5) -> int:
        """Close the current traversal: cells covered at least min_coverage count as cleaned at their visit.

        A cell's first cleaning only starts its clock: the dirt it held had an unknown history, so it is no
        sample of Eq. 6.1 (z_0 in Sec. 6.1.3). Returns the number of cells that got a new sample.
        """
        cleaned = self._pending_coverage >= min_coverage
        sampled = cleaned & np.isfinite(self.last_cleaned_s)
        self.dirt_sum[sampled] += self._pending_dirt[sampled]
        self.exposure_s[sampled] += self._pending_visit_s[sampled] - self.last_cleaned_s[sampled]
        self.sample_count[sampled] += 1
        self.last_cleaned_s[cleaned] = self._pending_visit_s[cleaned]
        self._reset_traversal()
        return int(sampled.sum())

    def traversal_cells(self) -> int:
        """Cells touched by the unit in the current traversal."""
        return int(np.count_nonzero(self._pending_coverage))

    def _reset_traversal(self) -> None:
        self._pending_dirt = np.zeros(self.grid.shape)
        self._pending_coverage = np.zeros(self.grid.shape)
        self._pending_visit_s = np.full(self.grid.shape, np.nan)

    def rate_per_s(self) -> np.ndarray:
        """Eq. 6.6: lambda_hat = sum z_i / sum (t_i - t_{i-1}); epsilon where no dirt was ever seen."""
        rate = np.full(self.grid.shape, self.epsilon_rate_per_s)
        seen = (self.exposure_s > 0) & (self.dirt_sum > 0)
        rate[seen] = self.dirt_sum[seen] / self.exposure_s[seen]
        return rate

    def expected_dirt(self, now_s: float, start_s: float | None = None) -> np.ndarray:
        """Eq. 6.3: E[N(t)] = lambda (t - s) since the last cleaning s (or since start_s where never cleaned)."""
        since = np.where(np.isfinite(self.last_cleaned_s), self.last_cleaned_s,
                         np.nan if start_s is None else start_s)
        return np.nan_to_num(self.rate_per_s() * np.clip(now_s - since, 0.0, None), nan=0.0)

    def observed_cells(self) -> int:
        return int(np.count_nonzero(self.exposure_s > 0))

    def seen(self) -> np.ndarray:
        """Cells the unit has passed over: cleaned in a traversal, with a learned rate, or touched in this one."""
        return np.isfinite(self.last_cleaned_s) | (self.exposure_s > 0) | (self._pending_coverage > 0)

    def restart_clocks(self) -> None:
        """Forget when each cell was last cleaned (a world whose time restarted): the next cleaning of every cell
        starts its clock again, as a first one does; the sums of Eq. 6.6 stay."""
        self.last_cleaned_s[:] = np.nan
        self.time_s = float("nan")

    def save(self, path: str | Path) -> None:
        """Write the map as .npz atomically (estimates survive across runs, as Sec. 6.1.3 needs)."""
        g = self.grid
        with atomic_write(path, "wb") as handle:
            np.savez(handle, resolution_m=g.resolution_m, width=g.width, height=g.height, origin_x_m=g.origin_x_m,
                     origin_y_m=g.origin_y_m, epsilon_rate_per_s=self.epsilon_rate_per_s, dirt_sum=self.dirt_sum,
                     exposure_s=self.exposure_s, last_cleaned_s=self.last_cleaned_s, sample_count=self.sample_count,
                     time_s=self.time_s)

    @classmethod
    def load(cls, path: str | Path) -> PoissonDirtMap:
        try:
            if Path(path).is_file() and not zipfile.is_zipfile(path):
                # np.load would take it for a pickle and suggest allow_pickle, which a map file never needs.
                raise ValueError("it is not a .npz archive (the dirt map format)")
            data = np.load(path)
            grid = GridGeometry(float(data["resolution_m"]), int(data["width"]), int(data["height"]),
                                float(data["origin_x_m"]), float(data["origin_y_m"]))
            last_cleaned = data["last_cleaned_s"].astype(float)
            # Maps saved before the sample count and the time were kept: no samples known, time of the last cleaning.
            samples = data["sample_count"].astype(np.int64) if "sample_count" in data else None
            latest = float(np.nanmax(last_cleaned)) if np.isfinite(last_cleaned).any() else float("nan")
            time_s = float(data["time_s"]) if "time_s" in data else latest
            loaded = cls(grid, float(data["epsilon_rate_per_s"]), data["dirt_sum"].astype(float),
                         data["exposure_s"].astype(float), last_cleaned, samples, time_s)
            _check_values(loaded)
            return loaded
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError(f"dirt map file '{path}' cannot be read: {exc}") from None


def _check_values(dirt_map: PoissonDirtMap) -> None:
    """A map from a file must hold what this module writes: sums, times and counts that are numbers >= 0."""
    for name in ("dirt_sum", "exposure_s", "sample_count"):
        values = getattr(dirt_map, name)
        if not (np.isfinite(values).all() and (values >= 0).all()):
            raise ValueError(f"{name} holds negative, NaN or infinite values")
    cleaned = dirt_map.last_cleaned_s[~np.isnan(dirt_map.last_cleaned_s)]
    if not (np.isfinite(cleaned).all() and (cleaned >= 0).all()):
        raise ValueError("last_cleaned_s holds negative or infinite times")
    if not (np.isfinite(dirt_map.epsilon_rate_per_s) and dirt_map.epsilon_rate_per_s >= 0):
        raise ValueError(f"epsilon_rate_per_s is {dirt_map.epsilon_rate_per_s}")
