"""The Monte Carlo localisation core (issue 14, item 1): the likelihood field against a hand-computed map, the
particle set's weighting, resampling and estimate."""
import math

import numpy as np
import pytest

from cleanbot_dirt.likelihood_field import LikelihoodField, RangeModel
from cleanbot_dirt.particle_filter import ParticleSet
from cleanbot_models.grid import GridGeometry
from cleanbot_models.odometry_motion_model import OdometryMotionModel

GRID = GridGeometry(0.1, 5, 5)   # 0.5 x 0.5 m, cell (row, col) centred at (0.05 + 0.1 col, 0.05 + 0.1 row)
MODEL = RangeModel(z_hit=0.9, z_rand=0.1, sigma_hit=0.1, laser_max_range=4.0, laser_likelihood_max_dist=0.25)


def _map():
    occupancy = np.zeros(GRID.shape, np.int8)
    occupancy[2, 2] = 100     # one occupied cell in the middle
    occupancy[0, 4] = -1      # one unknown cell in a corner
    return occupancy


def _log_p(distance_m: float) -> float:
    """Table 6.3 by hand: z_hit N(d; 0, sigma_hit) + z_rand / z_max."""
    hit = 0.9 / (0.1 * math.sqrt(2 * math.pi)) * math.exp(-0.5 * (distance_m / 0.1) ** 2)
    return math.log(hit + 0.1 / 4.0)


def test_the_likelihood_field_scores_end_points_as_computed_by_hand():
    field = LikelihoodField(_map(), GRID, MODEL)
    # distances: the occupied cell itself 0, its neighbours 0.1 m, the diagonal 0.141 m, two cells away 0.2 m,
    # the far corner (0, 0) 0.283 m capped at 0.25 m
    assert field.distance_m[2, 2] == 0 and field.distance_m[2, 3] == pytest.approx(0.1)
    assert field.distance_m[3, 3] == pytest.approx(math.sqrt(2) * 0.1)
    assert field.distance_m[0, 0] == pytest.approx(0.25)
    # A robot at (0.05, 0.25) looking along +x: a beam of 0.2 m ends in the occupied cell, one of 0.3 m in its right
    # neighbour, and one of 10 m (beyond the sensor's range: no return) is left out.
    pose = np.array([[0.05, 0.25, 0.0]])
    ranges = np.array([0.2, 0.3, 10.0])
    angles = np.zeros(3)
    expected = _log_p(0.0) + _log_p(0.1)
    assert field.scan_log_likelihood(pose, ranges, angles)[0] == pytest.approx(expected)
    assert field.scored_beam_count(np.r_[ranges, np.nan, np.inf, -1.0]) == 2    # the beams that were summed
    # An end point in the unknown corner and one outside the map score the random part only.
    corner = np.array([[0.05, 0.05, 0.0]])
    unknown_and_outside = field.scan_log_likelihood(corner, np.array([0.4, 0.8]), np.zeros(2))
    assert unknown_and_outside[0] == pytest.approx(2 * math.log(0.1 / 4.0))


def test_the_sensor_offset_moves_the_beams_with_the_robot():
    field = LikelihoodField(_map(), GRID, MODEL)
    # The sensor 0.1 m ahead of a robot at (0.05, 0.25) facing +x: a 0.1 m beam ends in the occupied cell.
    with_offset = field.scan_log_likelihood(np.array([[0.05, 0.25, 0.0]]), np.array([0.1]), np.zeros(1),
                                            sensor_offset=(0.1, 0.0, 0.0))
    assert with_offset[0] == pytest.approx(_log_p(0.0))


def test_the_range_model_refuses_an_inconsistent_mixture():
    with pytest.raises(ValueError, match="sum to 1"):
        RangeModel(z_hit=0.9, z_rand=0.3)
    with pytest.raises(ValueError, match="sigma_hit"):
        RangeModel(sigma_hit=0.0)


def test_low_variance_resampling_keeps_the_weighted_mean_and_equalises_the_weights():
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(-1, 1, 10000), rng.uniform(-1, 1, 10000), np.zeros(10000)])
    particles = ParticleSet(poses, rng.normal(0, 1, 10000))
    weighted_mean = particles.weights @ particles.poses
    assert particles.effective_sample_size() < 0.5 * len(particles)
    assert particles.resample_if_degenerate(rng)
    assert np.allclose(particles.weights, 1e-4)
    assert np.abs(particles.poses.mean(axis=0) - weighted_mean).max() < 0.01
    assert not particles.resample_if_degenerate(rng)   # equal weights: nothing to do


def test_weighing_moves_the_estimate_to_the_particles_that_explain_the_scan():
    rng = np.random.default_rng(1)
    particles = ParticleSet.gaussian((0.25, 0.25, 0.0), np.diag([0.01, 0.01, 0.01]), 2000, rng)
    field = LikelihoodField(_map(), GRID, MODEL)
    # From the true pose (0.05, 0.25, 0) the occupied cell is 0.2 m ahead.
    truth = np.array([0.05, 0.25, 0.0])
    particles.weigh(field.scan_log_likelihood(particles.poses, np.array([0.2, 0.2]), np.array([0.0, 0.01])))
    mean, covariance = particles.mean_and_covariance()
    assert abs(mean[0] - truth[0]) < abs(0.25 - truth[0])   # pulled from the prior's 0.25 towards 0.05
    assert covariance.shape == (3, 3) and np.all(np.linalg.eigvalsh(covariance) >= -1e-12)


def test_a_measurement_no_particle_explains_changes_nothing():
    particles = ParticleSet(np.zeros((3, 3)), np.log([0.2, 0.3, 0.5]))
    before = particles.log_weights.copy()
    particles.weigh(np.full(3, -np.inf))
    assert np.array_equal(particles.log_weights, before)
    with pytest.raises(ValueError, match="NaN"):
        particles.weigh(np.array([0.0, np.nan, 0.0]))
    assert np.array_equal(particles.log_weights, before)


def test_the_prediction_spreads_the_particles_by_the_odometry_model():
    rng = np.random.default_rng(2)
    particles = ParticleSet(np.zeros((5000, 3)))
    particles.predict((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), OdometryMotionModel.with_alphas(0.0, 0.0, 0.01, 0.0), rng)
    mean, covariance = particles.mean_and_covariance()
    assert mean[0] == pytest.approx(1.0, abs=0.01)
    assert math.sqrt(covariance[0, 0]) == pytest.approx(0.1, rel=0.05)   # sqrt(alpha3) x 1 m


def test_the_initial_gaussian_is_checked():
    with pytest.raises(ValueError, match="positive semi-definite"):
        ParticleSet.gaussian((0, 0, 0), np.diag([1.0, -1.0, 1.0]), 10)
    with pytest.raises(ValueError, match="at least one"):
        ParticleSet(np.zeros((0, 3)))
