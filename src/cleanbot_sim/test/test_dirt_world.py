"""Dirt on the simulated floor behaves as Eq. 6.1, 7.4 and 7.6 say (statistical checks with stated tolerances)."""
import numpy as np
import pytest

from cleanbot_models.cleaning_unit import CleaningUnit
from cleanbot_models.grid import GridGeometry
from cleanbot_sim.dirt_world import DirtWorld

GRID = GridGeometry(0.10, 30, 10)
UNIT = CleaningUnit(width_m=0.30, depth_m=0.05)
PASS = [(0.3, 0.5, 0.0), (2.7, 0.5, 0.0)]   # fully covers rows 4..5 of columns 3..26


def test_pollution_has_the_poisson_mean_of_each_cell():
    rate = np.zeros(GRID.shape)
    rate[:, :15] = 0.5
    world = DirtWorld(GRID, rate, 0.8, np.random.default_rng(0))
    world.pollute(200.0)
    assert world.dirt[:, 15:].sum() == 0
    # 150 cells with mean 100: the sample mean is within 4 standard errors (sd 10 / sqrt(150)).
    assert abs(world.dirt[:, :15].mean() - 100.0) < 4 * 10 / np.sqrt(150)


def test_fully_covered_cells_lose_p_clean_of_their_dirt_and_the_sensor_counts_it():
    p_clean = 0.7
    fractions, counts, removed_all = [], [], []
    for seed in range(40):
        world = DirtWorld(GRID, np.zeros(GRID.shape), p_clean, np.random.default_rng(seed))
        world.dirt[:] = 50
        removed = world.clean(PASS, UNIT)
        covered = world.dirt[4:6, 5:25]   # entirely inside the swath
        fractions.append(1.0 - covered.mean() / 50.0)
        removed_all.append(removed)
        counts.append(world.sense(removed))
        # Cells never driven over keep their dirt.
        assert (world.dirt[:2] == 50).all() and (world.dirt[8:] == 50).all()
    # Removed fraction: binomial with n = 2000 specks per run, sd sqrt(p(1-p)/2000) ~ 0.01; 40 runs.
    assert np.mean(fractions) == pytest.approx(p_clean, abs=4 * np.sqrt(p_clean * (1 - p_clean) / 2000 / 40))
    # Sensor: Poisson with mean = removed, so the mean difference is within 4 sd of sqrt(mean removed / runs).
    diff = np.mean(np.array(counts) - np.array(removed_all))
    assert abs(diff) < 4 * np.sqrt(np.mean(removed_all) / 40)


def test_adding_dirt_outside_the_map_is_rejected():
    world = DirtWorld(GRID, np.zeros(GRID.shape), 0.8, np.random.default_rng(0))
    with pytest.raises(ValueError, match="outside"):
        world.add([0], [GRID.width], [3])


def test_dirt_keeps_falling_while_the_robot_drives():
    # Eq. 6.1 all the time: a pass at t = 0 takes everything, a pass over the same cells at t = 100 s takes what
    # fell in between, though no time advance came; a ground-truth read draws the rest of the floor up to now.
    world = DirtWorld(GRID, np.full(GRID.shape, 0.5), 1.0, np.random.default_rng(3))
    world.dirt[:] = 20
    world.clean(PASS, UNIT, stamp_s=0.0)
    swath = world.dirt[4:6, 5:25]
    assert swath.sum() == 0
    again = world.clean(PASS, UNIT, stamp_s=100.0)
    # 40 cells fully inside the swath at 50 specks each on average (sd sqrt(2000) over them), plus the edges
    assert again >= 2000 - 4 * np.sqrt(2000)
    far = world.dirt[0, 0]
    added = world.settle(100.0)
    assert world.dirt[0, 0] >= far and added > 0 and world.settle(100.0) == 0   # drawn once up to a time

