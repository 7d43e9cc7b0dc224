import math

import numpy as np

from cleanbot_models.odometry_motion_model import NOISE_FREE, OdometryMotionModel, sample_odometry_step
from cleanbot_sim.diff_drive import integrate


def _drive(noise, seed):
    rng = np.random.default_rng(seed)
    truth, odom = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    for k in range(2000):
        w = 0.5 if (k // 200) % 2 else 0.0
        nxt = integrate(truth, 0.3, w, 0.02)
        odom = sample_odometry_step(odom, truth, nxt, noise, rng)
        truth = nxt
    return truth, odom


def test_zero_noise_odometry_equals_the_true_motion():
    truth, odom = _drive(NOISE_FREE, 0)
    assert np.allclose(truth, odom, atol=1e-9)


def test_drift_grows_with_the_noise_parameters():
    drifts = []
    for alpha in (0.001, 0.01, 0.1):
        errors = [
            math.dist(*(p[:2] for p in _drive(OdometryMotionModel.with_alphas(alpha, alpha, alpha, alpha), seed)))
            for seed in range(10)
        ]
        drifts.append(np.mean(errors))
    assert drifts[0] < drifts[1] < drifts[2]
    assert drifts[0] > 0


def test_backwards_motion_is_not_mistaken_for_a_half_turn():
    rng = np.random.default_rng(1)
    odom = sample_odometry_step((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (-0.1, 0.0, 0.0), NOISE_FREE, rng)
    assert np.allclose(odom, (-0.1, 0.0, 0.0))


def test_the_particle_update_samples_match_the_models_variances():
    """sample_odometry_motion's noise on rot1, trans and rot2, recovered from 20 000 moved poses, is zero-mean
    Gaussian with the model's variances: the normalised squared error is chi-square with 3 degrees of freedom."""
    from scipy import stats

    from cleanbot_models.odometry_motion_model import decompose_planar_motion, sample_odometry_motion

    # alpha3, alpha4 small enough that no sampled translation turns negative (its heading would then read as half a
    # turn off): the translation's deviation is 0.05 m of 0.41 m
    model = OdometryMotionModel.with_alphas(0.05, 0.02, 0.01, 0.005)
    start, odom_from, odom_to = np.array([1.0, 2.0, 0.3]), (0.0, 0.0, 0.0), (0.4, 0.1, 0.5)
    rot1, trans, rot2 = decompose_planar_motion(odom_from, odom_to)
    moved = sample_odometry_motion(np.tile(start, (20000, 1)), odom_from, odom_to, model, np.random.default_rng(3))
    delta = moved[:, :2] - start[:2]
    trans_hat = np.hypot(delta[:, 0], delta[:, 1])
    rot1_hat = np.arctan2(delta[:, 1], delta[:, 0]) - start[2]
    rot2_hat = (moved[:, 2] - start[2] - rot1_hat + np.pi) % (2 * np.pi) - np.pi
    noise = np.column_stack([rot1 - rot1_hat, trans - trans_hat, rot2 - rot2_hat])
    chi2 = (noise ** 2 / np.array(model.variances(rot1, trans, rot2))).sum(axis=1)
    assert abs(chi2.mean() - 3.0) < 0.1
    assert abs(np.mean(chi2 < stats.chi2.ppf(0.95, 3)) - 0.95) < 0.01
    assert np.abs(noise.mean(axis=0)).max() < 0.01


def test_the_particle_update_and_the_simulators_odometry_apply_the_same_motion():
    from cleanbot_models.odometry_motion_model import sample_odometry_motion

    rng = np.random.default_rng(0)
    start, odom_from, odom_to = (0.5, -1.0, 2.9), (1.0, 1.0, 0.2), (1.3, 1.1, -3.0)
    one = sample_odometry_step(start, odom_from, odom_to, NOISE_FREE, rng)
    many = sample_odometry_motion(np.tile(start, (4, 1)), odom_from, odom_to, NOISE_FREE, rng)
    assert np.allclose(many, one, atol=1e-12)
