"""The joint pose and dirt filter of thesis ch. 7 (cleanbot_dirt.joint_filter): the dirt actuator and sensor models
against scipy's binomial and Poisson laws, the lazy dirt and its Eq. 7.11 collapse against an eager filter, and an
update whose work does not depend on the map's size."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from cleanbot_dirt.joint_filter import DirtModel, JointFilter, dirt_sensor_log_likelihood
from cleanbot_dirt.particle_filter import ParticleSet
from cleanbot_dirt.sensor_paths import rigid_offsets, swept_samples
from cleanbot_models.cleaning_unit import CleaningUnit, cells_under_unit
from cleanbot_models.dirt_actuator import pass_over
from cleanbot_models.grid import GridGeometry
from cleanbot_models.odometry_motion_model import OdometryMotionModel

GRID = GridGeometry(0.10, 12, 5)             # 1.2 m x 0.5 m
MOTION = OdometryMotionModel(0.01, 0.001, 0.01, 0.001)
MODEL = DirtModel(p_clean=0.8)
STEP_M = 0.02
DRIVE = [(0.05 + STEP_M * k, 0.25, 0.0) for k in range(72)]   # along the middle row, off the map's east end


def test_a_whole_pass_in_small_steps_removes_binomially_as_eq_7_4_says():
    rng = np.random.default_rng(0)
    d, p, runs = 30, 0.8, 4000
    slivers = np.full(8, 1 / 8)                               # a pass over the cell in eight steps
    removed_total = np.zeros(runs, np.int64)
    dirt, specks, passed = np.full(runs, d), np.zeros(runs, np.int64), np.zeros(runs)
    for fraction in slivers:
        removed, dirt, specks, passed = pass_over(dirt, specks, passed, np.full(runs, fraction), p, rng)
        removed_total += removed
    observed = np.bincount(removed_total, minlength=d + 1)
    expected = stats.binom.pmf(np.arange(d + 1), d, p) * runs
    pooled = expected >= 5                                    # the chi-square test's usual rule
    statistic = ((observed[pooled] - expected[pooled]) ** 2 / expected[pooled]).sum()
    assert statistic < stats.chi2.ppf(0.999, pooled.sum() - 1), (observed, expected.round(1))
    # half a pass offers half the specks
    half, *_ = pass_over(np.full(runs, d), np.zeros(runs, np.int64), np.zeros(runs), np.full(runs, 0.5), 1.0, rng)
    assert half.mean() == pytest.approx(d / 2, abs=4 * np.sqrt(d * 0.25 / runs))


def test_the_dirt_sensor_likelihood_is_poisson_in_the_removed_dirt_with_a_stated_floor():
    removed = np.array([0, 1, 4, 12])
    for count in (0, 1, 3, 9):
        got = dirt_sensor_log_likelihood(count, removed, 0.1)
        want = stats.poisson.logpmf(count, np.where(removed > 0, removed, 0.1 if count else 0))
        np.testing.assert_allclose(got, want)
    assert dirt_sensor_log_likelihood(0, np.array([0]), 0.1)[0] == 0.0       # nothing removed, nothing counted


def _filter(seed, grid=GRID, prior=5.0, count=60):
    rng = np.random.default_rng(seed)
    particles = ParticleSet.gaussian(DRIVE[0], np.diag([1e-4, 1e-4, 1e-4]), count, rng)
    return JointFilter(particles, grid, np.full(grid.shape, prior), MODEL, rng)


class _EagerFilter:
    """The reference: every particle carries every cell's amount, drawn at the start, never collapsed."""

    def __init__(self, seed, prior=5.0, count=60):
        self.rng = np.random.default_rng(seed)
        self.particles = ParticleSet.gaussian(DRIVE[0], np.diag([1e-4, 1e-4, 1e-4]), count, self.rng)
        self.dirt = self.rng.poisson(prior, (count, GRID.width * GRID.height))
        self.specks = np.zeros_like(self.dirt)
        self.passed = np.zeros(self.dirt.shape)
        self.removed = np.zeros(count, np.int64)

    def move(self, a, b):
        starts = self.particles.poses.copy()
        self.particles.predict(a, b, MOTION, self.rng)
        cells, counts = swept_samples(GRID, MODEL.unit, np.array([a, b]), rigid_offsets(a, starts))
        fractions = np.minimum(counts, 16) / 16
        touched = fractions > 0
        sub = (slice(None), cells)
        removed, dirt, specks, passed = pass_over(self.dirt[sub][touched], self.specks[sub][touched],
                                                  self.passed[sub][touched], fractions[touched], MODEL.p_clean,
                                                  self.rng)
        for array, values in ((self.dirt, dirt), (self.specks, specks), (self.passed, passed)):
            block = array[sub]
            block[touched] = values
            array[sub] = block
        per_particle = np.zeros(touched.shape, np.int64)
        per_particle[touched] = removed
        self.removed += per_particle.sum(axis=1)
        rows, cols = np.divmod(np.arange(GRID.width * GRID.height), GRID.width)
        under = cells_under_unit(GRID, MODEL.unit, self.particles.poses, rows, cols)
        self.specks[~under], self.passed[~under] = 0, 0.0

    def weigh(self, count):
        self.particles.weigh(dirt_sensor_log_likelihood(count, self.removed, MODEL.count_floor))
        self.removed[:] = 0

    def belief(self):
        return (self.particles.weights @ self.dirt).reshape(GRID.shape)


def _truth_counts(seed):
    """A ground truth for the readings: the same actuator on one amount per cell, the sensor every 5 steps."""
    rng = np.random.default_rng(1000 + seed)
    dirt = rng.poisson(5.0, GRID.width * GRID.height)
    specks, passed, counts, removed_since = np.zeros_like(dirt), np.zeros(dirt.shape), [], 0
    for k, (a, b) in enumerate(zip(DRIVE[:-1], DRIVE[1:])):
        cells, samples = swept_samples(GRID, MODEL.unit, np.array([a, b]), np.zeros((1, 3)))
        removed, dirt[cells], specks[cells], passed[cells] = pass_over(
            dirt[cells], specks[cells], passed[cells], np.minimum(samples[0], 16) / 16, MODEL.p_clean, rng)
        removed_since += int(removed.sum())
        if k % 5 == 4:
            counts.append(int(rng.poisson(removed_since)) if removed_since else 0)
            removed_since = 0
        else:
            counts.append(None)
    return counts


def test_lazy_dirt_and_its_collapse_give_the_belief_of_an_eager_filter():
    lazy_beliefs, eager_beliefs = [], []
    for seed in range(30):
        counts = _truth_counts(seed)
        lazy, eager = _filter(seed), _EagerFilter(seed + 500)
        for (a, b), count in zip(zip(DRIVE[:-1], DRIVE[1:]), counts):
            lazy.move(a, b, MOTION)
            eager.move(a, b)
            if count is not None:
                lazy.weigh_dirt_reading(count)
                eager.weigh(count)
                lazy.resample_if_degenerate()
        assert len(lazy.held_cells) == 0          # the robot left the map: every cell collapsed (Eq. 7.11)
        lazy_beliefs.append(lazy.belief())
        eager_beliefs.append(eager.belief())
    lazy_mean, eager_mean = np.mean(lazy_beliefs, axis=0), np.mean(eager_beliefs, axis=0)
    spread = np.std(np.array(lazy_beliefs) - np.array(eager_beliefs), axis=0) / np.sqrt(30)
    assert (np.abs(lazy_mean - eager_mean) <= 4 * spread + 0.05).all(), (lazy_mean - eager_mean).round(2)
    # the swath (rows 1..3, fully passed) lost about p_clean of its dirt, the edge rows kept theirs
    assert lazy_mean[2, 2:10].mean() == pytest.approx(5.0 * (1 - MODEL.p_clean), abs=0.4)
    assert lazy_mean[[0, 4]].mean() == pytest.approx(5.0, abs=0.3)


def test_an_update_does_the_same_work_on_a_map_a_hundred_times_larger():
    big = GridGeometry(0.10, 120, 50)             # the small map is its south-west corner
    small, large = _filter(7), _filter(7, grid=big)
    inside = DRIVE[:45]                           # the unit stays on the small map
    for a, b in zip(inside[:-1], inside[1:]):
        small.move(a, b, MOTION)
        large.move(a, b, MOTION)
        np.testing.assert_array_equal(small.particles.poses, large.particles.poses)
        # the same cells held, by their (row, col): per-particle state only where the particles' units are (a
        # 0.30 x 0.05 m unit overlaps at most 5 x 2 cells of 0.1 m, a few more over the particles' spread)
        held_small = {divmod(int(c), GRID.width) for c in small.held_cells}
        held_large = {divmod(int(c), big.width) for c in large.held_cells}
        assert held_small == held_large and len(held_small) <= 16
    np.testing.assert_allclose(small.belief(), large.belief()[:GRID.height, :GRID.width])


def test_resampling_carries_each_particle_s_dirt_and_bad_input_is_refused():
    f = _filter(3, count=40)
    for a, b in zip(DRIVE[:3], DRIVE[1:4]):
        f.move(a, b, MOTION)
    before = f._dirt.copy()
    f.particles.log_weights = np.log(np.r_[np.full(39, 1e-6), 1.0])
    f.particles.weigh(np.zeros(40))                    # normalise
    assert f.resample_if_degenerate()
    assert (f._dirt == before[:, [39]]).all()          # every particle is the heavy one now, with its dirt
    with pytest.raises(ValueError, match="negative"):
        f.weigh_dirt_reading(-1)
    with pytest.raises(ValueError, match="prior dirt is"):
        JointFilter(f.particles, GRID, np.zeros((3, 3)), MODEL, np.random.default_rng(0))
    with pytest.raises(ValueError, match="p_clean"):
        DirtModel(p_clean=1.5)
    assert CleaningUnit().width_m == 0.30


def test_new_particles_collapse_the_held_cells_first_and_the_saved_belief_is_the_belief(tmp_path):
    f = _filter(4, count=40)
    for a, b in zip(DRIVE[:10], DRIVE[1:11]):
        f.move(a, b, MOTION)
    held, belief = f.held_cells, f.belief()
    assert len(held)
    path = tmp_path / "belief.npz"
    f.save(path)
    with np.load(path) as saved:
        np.testing.assert_allclose(saved["expected_dirt"], belief)
        assert set(saved["held_cells"]) == set(held) and saved["p_clean"] == MODEL.p_clean
    # a kidnapped robot told where it is: new particles elsewhere; what the old ones held stays as their mean
    rng = np.random.default_rng(1)
    released = f.replace_particles(ParticleSet.gaussian(DRIVE[40], np.diag([1e-4, 1e-4, 1e-4]), 25, rng))
    assert set(released) == set(held) and not len(f.held_cells) and len(f.removed) == 25
    np.testing.assert_allclose(f.belief(), belief)
    f.move(DRIVE[40], DRIVE[41], MOTION)           # the new set moves and cleans as any other
    assert len(f.held_cells) and f.belief().sum() <= belief.sum()
    with pytest.raises(ValueError, match="NaN"):
        f.weigh_dirt_reading(float("nan"))
