"""The joint particle filter over the robot's pose and the floor's dirt (thesis Sec. 7.1, 7.2.1; no ROS here).

Each particle is a pose hypothesis with the dirt of the cells it has touched (Eq. 7.7). A step of the robot moves
every particle by a sample of the odometry motion model (the proposal, Eq. 7.9), then its cleaning unit removes
dirt along its own swept path by a sample of the dirt actuator (Eq. 7.4, cleanbot_models.dirt_actuator, the
simulator's model). A dirt-sensor reading weighs each particle by Eq. 7.6, Poisson with the dirt that particle
removed since the previous reading, and a scan by the range likelihood (the ch. 6 likelihood field): Eq. 7.10 is
the product. Resampling is the ch. 6 set's low-variance resampling, the dirt travelling with its particle.

Lazy dirt (Sec. 7.2.1), so that an update costs the same on any map size: a cell no particle holds has one value
for all particles, the mean lambda of its Poisson belief (at the start the prior d_0, the ch. 6 map's expected dirt
at the cycle's start, Eq. 6.3). When a particle's unit first passes over a cell, the particle draws the cell's
amount from Poisson(lambda); the cell is then held, with every particle's own amount (a particle that has not
entered it still has lambda), until no particle's unit is over it any more, when the amounts collapse to their
weighted mean (Eq. 7.11) and the cell is released. Only held cells have per-particle state.

Where the thesis leaves a choice open, what is done here:
- A particle's swept path over a step is the odometry's path between the step's two odometry poses carried
  rigidly onto the particle's pose at the step's start (sensor_paths.swept_samples, which dirt_map's particle
  learning shares): the particle moved as the odometry did; its own sampled motion differs by the motion noise
  of one step, millimetres.
- "Held": the particle's unit lies over part of the cell at its pose (the footprint, not the robot's centre; the
  exact overlap, cleaning_unit.cells_under_unit, which also ends the simulator's passes), so a cell being cleaned
  keeps its per-particle amounts for the whole pass.
- Eq. 7.6 gives a count above zero probability zero where a particle removed nothing; such a particle scores as
  if it had removed `count_floor` (0.1), so that one count does not end every hypothesis that has not yet reached
  the dirt. A count of zero where nothing was removed scores 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from cleanbot_dirt.particle_filter import DEFAULT_RESAMPLE_BELOW, ParticleSet
from cleanbot_dirt.sensor_paths import SAMPLES_PER_AXIS, rigid_offsets, swept_samples
from cleanbot_models.cleaning_unit import CleaningUnit, cells_under_unit
from cleanbot_models.dirt_actuator import pass_over
from cleanbot_models.grid import GridGeometry
from cleanbot_models.odometry_motion_model import OdometryMotionModel
from cleanbot_tools.files import atomic_write

NOT_SAMPLED = -1     # a held cell's amount for a particle that has not entered it: the cell's mean stands for it


@dataclass(frozen=True)
class DirtModel:
    """The cleaning unit's p_clean and shape, and the Eq. 7.6 floor (module docstring)."""
    p_clean: float
    unit: CleaningUnit = CleaningUnit()
    count_floor: float = 0.1
    samples_per_axis: int = SAMPLES_PER_AXIS

    def __post_init__(self):
        if not 0.0 <= self.p_clean <= 1.0:
            raise ValueError(f"p_clean must be in [0, 1], got {self.p_clean}")
        if not (math.isfinite(self.count_floor) and self.count_floor > 0):
            raise ValueError(f"count_floor must be a positive number, got {self.count_floor}")


def dirt_sensor_log_likelihood(count: int, removed: np.ndarray, count_floor: float) -> np.ndarray:
    """Eq. 7.6: log Poiss(count; removed) per particle, with removed = 0 and a count above zero scored at
    count_floor (module docstring)."""
    removed = np.asarray(removed, float)
    if count == 0:
        return -removed
    return stats.poisson.logpmf(count, np.where(removed > 0, removed, count_floor))


class JointFilter:
    def __init__(self, particles: ParticleSet, grid: GridGeometry, prior_dirt: np.ndarray, model: DirtModel,
                 rng: np.random.Generator):
        """prior_dirt: the expected dirt d_0 of every cell of grid at the start (the mean of its Poisson belief)."""
        prior_dirt = np.asarray(prior_dirt, float)
        if prior_dirt.shape != grid.shape:
            raise ValueError(f"the prior dirt is {prior_dirt.shape}, the grid {grid.shape}")
        if not np.isfinite(prior_dirt).all() or (prior_dirt < 0).any():
            raise ValueError("the prior dirt must be finite and non-negative")
        self.particles, self.grid, self.model, self.rng = particles, grid, model, rng
        self.mean = prior_dirt.ravel().copy()              # lambda of every cell no particle holds
        count = len(particles)
        self._slot_of = np.full(grid.width * grid.height, -1, np.int64)   # cell -> slot of a held cell
        self._cells = np.empty(0, np.int64)                  # the cell of each slot
        self._dirt = np.empty((0, count), np.int64)          # per slot and particle: amount, or NOT_SAMPLED
        self._passed_specks = np.empty((0, count), np.int64)
        self._passed_fraction = np.empty((0, count))
        self.removed = np.zeros(count, np.int64)             # per particle, since the last dirt reading

    # --- the state ------------------------------------------------------------------------------
    @property
    def held_cells(self) -> np.ndarray:
        """Row-major indices of the cells with per-particle amounts now."""
        return self._cells.copy()

    def belief(self) -> np.ndarray:
        """The expected dirt of every cell (H, W): its lambda, or for a held cell the particles' weighted mean
        (Eq. 7.11 without releasing it)."""
        expected = self.mean.copy()
        if len(self._cells):
            expected[self._cells] = self._weighted_amounts()
        return expected.reshape(self.grid.shape)

    def _weighted_amounts(self) -> np.ndarray:
        amounts = np.where(self._dirt == NOT_SAMPLED, self.mean[self._cells][:, None], self._dirt)
        return amounts @ self.particles.weights

    # --- a step ---------------------------------------------------------------------------------
    def move(self, odom_from, odom_to, motion: OdometryMotionModel) -> None:
        """One step of the robot: every particle moved by a sample of the motion model, then its unit's dirt removal
        along its swept path (the proposal of Eq. 7.9); the removed dirt adds up until the next dirt reading."""
        starts = self.particles.poses.copy()
        self.particles.predict(odom_from, odom_to, motion, self.rng)
        path = np.array([odom_from, odom_to], float)
        cells, counts = swept_samples(self.grid, self.model.unit, path, rigid_offsets(path[0], starts),
                                      self.model.samples_per_axis)
        if len(cells):
            self._clean(cells, np.minimum(counts, self.model.samples_per_axis ** 2) / self.model.samples_per_axis ** 2)
        self._release_left_cells()

    def _clean(self, cells: np.ndarray, fractions: np.ndarray) -> None:
        """Eq. 7.4 on the cells each particle's unit newly passed over: fractions (K, n) of the n cells."""
        slots = self._hold(cells)
        # (cell, particle) pairs the units passed over, cell-major: each array is read and written at them alone
        cell, particle = np.nonzero(fractions.T > 0)
        at = (slots[cell], particle)
        dirt = self._dirt[at]
        first = dirt == NOT_SAMPLED
        if first.any():                                                   # entering: a draw from the cell's belief
            dirt[first] = self.rng.poisson(self.mean[cells[cell[first]]])
        removed, self._dirt[at], self._passed_specks[at], self._passed_fraction[at] = pass_over(
            dirt, self._passed_specks[at], self._passed_fraction[at], fractions[particle, cell], self.model.p_clean,
            self.rng)
        self.removed += np.bincount(particle, weights=removed, minlength=len(self.removed)).astype(np.int64)

    def _hold(self, cells: np.ndarray) -> np.ndarray:
        """The slots of cells, new ones for cells not held yet (every particle NOT_SAMPLED there)."""
        new = cells[self._slot_of[cells] < 0]
        if len(new):
            count = len(self.particles)
            self._slot_of[new] = len(self._cells) + np.arange(len(new))
            self._cells = np.concatenate([self._cells, new])
            self._dirt = np.vstack([self._dirt, np.full((len(new), count), NOT_SAMPLED, np.int64)])
            self._passed_specks = np.vstack([self._passed_specks, np.zeros((len(new), count), np.int64)])
            self._passed_fraction = np.vstack([self._passed_fraction, np.zeros((len(new), count))])
        return self._slot_of[cells]

    def _release_left_cells(self) -> None:
        """A particle whose unit left a held cell ends its pass there; a cell no particle's unit is over collapses
        to its weighted mean (Eq. 7.11) and is released."""
        if not len(self._cells):
            return
        rows, cols = np.divmod(self._cells, self.grid.width)
        under = cells_under_unit(self.grid, self.model.unit, self.particles.poses, rows, cols).T   # (cells, K)
        self._passed_specks[~under] = 0
        self._passed_fraction[~under] = 0.0
        left = ~under.any(axis=1)
        if left.any():
            self.mean[self._cells[left]] = self._weighted_amounts()[left]
            self._slot_of[self._cells[left]] = -1
            keep = ~left
            self._cells, self._dirt = self._cells[keep], self._dirt[keep]
            self._passed_specks, self._passed_fraction = self._passed_specks[keep], self._passed_fraction[keep]
            self._slot_of[self._cells] = np.arange(len(self._cells))

    def replace_particles(self, particles: ParticleSet) -> np.ndarray:
        """A new particle set (a re-initialisation: a kidnapped robot told where it is). The new particles hold no
        cell, so every held cell collapses to its weighted mean first (Eq. 7.11); returns those cells."""
        released = self._cells.copy()
        if len(released):
            self.mean[released] = self._weighted_amounts()
            self._slot_of[released] = -1
        count = len(particles)
        self.particles = particles
        self._cells = np.empty(0, np.int64)
        self._dirt = np.empty((0, count), np.int64)
        self._passed_specks = np.empty((0, count), np.int64)
        self._passed_fraction = np.empty((0, count))
        self.removed = np.zeros(count, np.int64)
        return released

    def save(self, path) -> None:
        """The belief (expected dirt of every cell, held ones at their weighted mean) and the grid, as .npz,
        written atomically: a run stopped at any moment leaves the last whole belief."""
        g = self.grid
        with atomic_write(path, "wb") as handle:
            np.savez(handle, expected_dirt=self.belief(), held_cells=self.held_cells, resolution_m=g.resolution_m,
                     width=g.width, height=g.height, origin_x_m=g.origin_x_m, origin_y_m=g.origin_y_m,
                     p_clean=self.model.p_clean)

    # --- weights --------------------------------------------------------------------------------
    def weigh_dirt_reading(self, count: int) -> None:
        """Eq. 7.6 for a dirt-sensor count over the steps since the previous reading; starts the next interval."""
        if not (math.isfinite(count) and count >= 0 and count == int(count)):
            raise ValueError(f"a dirt count must be a whole number, not negative or NaN, got {count}")
        self.particles.weigh(dirt_sensor_log_likelihood(int(count), self.removed, self.model.count_floor))
        self.removed[:] = 0

    def weigh_scan(self, log_likelihoods: np.ndarray) -> None:
        """The range model's part of Eq. 7.10 (likelihood_field.scan_log_likelihood at the particles' poses)."""
        self.particles.weigh(log_likelihoods)

    def resample_if_degenerate(self, below: float = DEFAULT_RESAMPLE_BELOW) -> bool:
        """Low-variance resampling when the effective sample size is under below x K; the dirt goes with its
        particle. True when it resampled."""
        if self.particles.effective_sample_size() >= below * len(self.particles):
            return False
        ancestors = self.particles.resample(self.rng)
        self._dirt = self._dirt[:, ancestors]
        self._passed_specks = self._passed_specks[:, ancestors]
        self._passed_fraction = self._passed_fraction[:, ancestors]
        self.removed = self.removed[ancestors]
        return True

