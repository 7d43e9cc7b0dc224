"""Learning the dirt map under localisation uncertainty (thesis Sec. 6.3.1): a reading's count split evenly over the
localiser's particles, each particle's share over the floor its own unit swept (sensor_paths.swept_share)."""
import math

import numpy as np
import pytest

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_dirt.sensor_paths import ReadingPaths, SweptPath, particle_offsets, swept_share
from cleanbot_models.cleaning_unit import CleaningUnit, covered_fraction
from cleanbot_models.grid import GridGeometry

GRID = GridGeometry(0.10, 80, 60)
UNIT = CleaningUnit(0.30, 0.05)     # about three 0.10 m cells wide


def _drive(seconds=3.0, rate_hz=6.0, speed=0.3, turn_rad_s=0.2):
    """Poses of a robot driving from (1.5, 2.05) and turning slowly, at the localizer's update rate."""
    stamps = np.arange(1, int(seconds * rate_hz) + 1) / rate_hz
    yaw = turn_rad_s * stamps
    return stamps, np.column_stack([1.5 + speed * np.sin(yaw) / turn_rad_s,
                                    2.05 + speed * (1 - np.cos(yaw)) / turn_rad_s, yaw])


def _readings(seconds=3.0, period=0.1):
    rng = np.random.default_rng(3)
    return [(round(k * period, 6), period, int(rng.poisson(4.0))) for k in range(3, int(round(seconds / period)))]


def _learn(clouds, stamps, readings) -> tuple[PoissonDirtMap, list]:
    """A map fed as the dirt_map node feeds it: clouds[i] is the particle set at stamps[i] (None: a single pose,
    which is then clouds' mean pose given as the pose); returns the map and (SweptPath, SweptShare) of every
    reading, in reading order."""
    paths, shares, dirt_map = ReadingPaths(1.0), [], PoissonDirtMap(GRID)
    events = sorted([(t, 0, i) for i, t in enumerate(stamps)] + [(r[0], 1, r) for r in readings])
    for _t, kind, item in events:
        if kind == 0:
            pose, cloud = clouds[item]
            outcomes = paths.add_pose(stamps[item], pose) if cloud is None else \
                paths.add_pose(stamps[item], *particle_offsets(cloud))
        else:
            outcomes = paths.add_reading(*item)
        for outcome in outcomes:
            assert isinstance(outcome, SweptPath), outcome
            swept = swept_share(GRID, UNIT, outcome.poses, outcome.particles)
            dirt_map.observe(swept.rows, swept.cols, swept.coverage, float(outcome.count), outcome.stamp_s,
                             swept.share)
            shares.append((outcome, swept))
    return dirt_map, shares


def _pending(dirt_map):
    return dirt_map._pending_dirt, dirt_map._pending_coverage


def test_one_particle_is_the_single_pose_result_exactly():
    stamps, poses = _drive()
    readings = _readings()
    single, single_shares = _learn([(p, None) for p in poses], stamps, readings)
    one, one_shares = _learn([(None, p[None, :]) for p in poses], stamps, readings)
    for a, b in zip(_pending(single), _pending(one)):
        assert np.array_equal(a, b)
    assert len(single_shares) == len(one_shares) > 0.9 * len(readings)
    for (_, a), (_, b) in zip(single_shares, one_shares):
        assert np.array_equal(a.rows, b.rows) and np.array_equal(a.cols, b.cols)
        assert np.array_equal(a.share, b.share) and np.array_equal(a.coverage, b.coverage)
    # ... and one pose shares as before the particles came: in proportion to covered_fraction on the grid (the
    # simulator's removal model), the same cells, the same fractions up to rounding.
    for path, swept in single_shares:
        rows, cols, fractions = covered_fraction(GRID, UNIT, path.poses, newly_covered=True)
        assert np.array_equal(rows, swept.rows) and np.array_equal(cols, swept.cols)
        assert np.allclose(fractions, swept.coverage) and np.allclose(fractions / fractions.sum(), swept.share)


def test_k_identical_particles_are_the_single_pose_result():
    stamps, poses = _drive()
    readings = _readings()
    single, _ = _learn([(p, None) for p in poses], stamps, readings)
    identical, _ = _learn([(None, np.repeat(p[None, :], 500, axis=0)) for p in poses], stamps, readings)
    for a, b in zip(_pending(single), _pending(identical)):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)


def test_two_clusters_of_particles_split_the_count_half_and_half_between_their_footprints():
    stamps, poses = _drive(turn_rad_s=1e-9)          # straight along y = 2.05
    readings = _readings()
    clouds = [(None, np.vstack([np.repeat(p[None, :], 250, axis=0),
                                np.repeat((p + [0.0, 1.0, 0.0])[None, :], 250, axis=0)])) for p in poses]
    dirt_map, _ = _learn(clouds, stamps, readings)
    dirt, coverage = _pending(dirt_map)
    total = sum(r[2] for r in readings)
    near, far = dirt[15:26].sum(), dirt[25:36].sum()     # the lane at y = 2.05 and the one at y = 3.05
    assert near + far == pytest.approx(total)
    assert near == pytest.approx(total / 2) and far == pytest.approx(total / 2)
    # Each lane was swept by half of the hypotheses: its cells are half covered in expectation.
    assert coverage[20, 20] == pytest.approx(0.5) and coverage[30, 20] == pytest.approx(0.5)
    # Unequal clusters share by their number of particles (every particle weighs the same after resampling).
    clouds = [(None, np.vstack([np.repeat(p[None, :], 400, axis=0),
                                np.repeat((p + [0.0, 1.0, 0.0])[None, :], 100, axis=0)])) for p in poses]
    dirt, _ = _pending(_learn(clouds, stamps, readings)[0])
    assert dirt[15:26].sum() == pytest.approx(0.8 * total) and dirt[25:36].sum() == pytest.approx(0.2 * total)


@pytest.mark.parametrize("count", [1, 2, 7, 500])
def test_the_count_is_conserved_whatever_the_particles(count):
    rng = np.random.default_rng(count)
    stamps, poses = _drive()
    readings = _readings()
    # A spread cloud, some particles beyond the grid's edge (x < 0): their share goes to the others. The cloud keeps
    # its shape along the drive (as a localiser's does between two updates) but comes in another order each time.
    spread = rng.normal(0.0, [0.5, 0.3, 0.5], (count, 3)) - [1.4, 0.0, 0.0]
    clouds = [(None, p + rng.permutation(spread)) for p in poses]
    dirt_map, shares = _learn(clouds, stamps, readings)
    assert all(s.share.sum() == pytest.approx(1.0) for _, s in shares if s.rows.size)
    assert _pending(dirt_map)[0].sum() == pytest.approx(sum(r[2] for r in readings))
    assert all((s.coverage <= 1.0).all() for _, s in shares)


def test_a_particle_sweeps_the_mean_path_carried_rigidly_onto_it():
    """The correspondence between sets: a particle moved as the mean did and ends where it is; so its footprint is
    the footprint of the mean's path moved by the particle's offset (here a shift and a quarter turn)."""
    path = np.array([(2.0, 2.0, 0.0), (2.03, 2.0, 0.0)])
    particle = np.array([4.0, 3.0, math.pi / 2])     # the mean at path[-1] is carried onto it
    mean, offsets = particle_offsets(particle[None, :])
    assert np.allclose(mean, particle)
    both = np.array([path[-1], particle])
    mean, offsets = particle_offsets(both)
    # Each offset carries the mean onto its particle.
    c, s = np.cos(offsets[:, 2]), np.sin(offsets[:, 2])
    carried = np.column_stack([c * mean[0] - s * mean[1] + offsets[:, 0], s * mean[0] + c * mean[1] + offsets[:, 1],
                               mean[2] + offsets[:, 2]])
    assert np.allclose(carried, both)
    # The particle's own path: the mean path moved so that its end is the particle, x along the particle's yaw.
    own_path = np.array([(4.0, 2.97, math.pi / 2), particle])
    moved = swept_share(GRID, UNIT, path, _offset_onto(path[-1], particle))
    expected = swept_share(GRID, UNIT, own_path)
    assert np.array_equal(moved.rows, expected.rows) and np.array_equal(moved.cols, expected.cols)
    assert np.abs(moved.coverage - expected.coverage).max() <= 1 / 16 + 1e-9   # one area sample of 16 per cell


def _offset_onto(pose, particle):
    """The offset (particle_offsets' kind) that carries pose onto particle."""
    turn = particle[2] - pose[2]
    c, s = math.cos(turn), math.sin(turn)
    return np.array([[particle[0] - (c * pose[0] - s * pose[1]), particle[1] - (s * pose[0] + c * pose[1]), turn]])


def test_the_order_of_the_particles_in_a_set_does_not_matter():
    """Resampling reorders a set (index i is a copy of some ancestor): no index is taken to be the same hypothesis
    as in the set before, so a shuffled set teaches the same."""
    rng = np.random.default_rng(5)
    stamps, poses = _drive()
    readings = _readings()
    clouds = [p + rng.normal(0.0, [0.03, 0.03, 0.03], (200, 3)) for p in poses]
    ordered, _ = _learn([(None, c) for c in clouds], stamps, readings)
    shuffled, _ = _learn([(None, rng.permutation(c)) for c in clouds], stamps, readings)
    for a, b in zip(_pending(ordered), _pending(shuffled)):
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12)


def test_a_spread_cloud_spreads_the_dirt_and_a_tight_one_matches_the_true_pose():
    rng = np.random.default_rng(6)
    stamps, poses = _drive(turn_rad_s=1e-9)
    readings = _readings()
    truth, _ = _learn([(p, None) for p in poses], stamps, readings)
    tight, _ = _learn([(None, p + rng.normal(0, [0.01, 0.01, 0.01], (500, 3))) for p in poses], stamps, readings)
    wide, _ = _learn([(None, p + rng.normal(0, [0.0, 0.3, 0.0], (500, 3))) for p in poses], stamps, readings)
    t, n, w = (_pending(m)[0] for m in (truth, tight, wide))
    assert np.abs(t - n).sum() < 0.2 * t.sum()
    assert np.count_nonzero(w > 1e-9) > 3 * np.count_nonzero(t)
    assert w.max() < 0.5 * t.max()


def test_particle_sets_of_any_size_are_taken_and_empty_or_nan_ones_refused():
    stamps, poses = _drive(seconds=1.0)
    sizes = [1, 3, 500, 2, 50, 1]
    clouds = [(None, np.repeat(p[None, :], k, axis=0)) for p, k in zip(poses, sizes)]
    dirt_map, shares = _learn(clouds, stamps[:len(sizes)], _readings(seconds=1.0))
    assert shares and _pending(dirt_map)[0].sum() > 0
    with pytest.raises(ValueError, match="at least one particle"):
        particle_offsets(np.empty((0, 3)))
    with pytest.raises(ValueError, match="finite"):
        particle_offsets([(1.0, 1.0, 0.0), (math.nan, 1.0, 0.0)])


def test_shares_that_do_not_sum_to_one_are_refused():
    with pytest.raises(ValueError, match="sum to 1"):
        PoissonDirtMap(GRID).observe([0, 0], [0, 1], [1.0, 1.0], 3.0, 1.0, [0.5, 0.6])
