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
