"""Noisy wheel odometry: the odometry motion model of Probabilistic Robotics (Thrun et al., ch. 5.4).

The true motion between two poses is split into rotation, translation, rotation; each part is perturbed with
zero-mean Gaussian noise whose variance grows with the motion (alpha1..alpha4), and the odometry pose is
advanced by the perturbed motion. With all alphas zero the odometry equals the true motion exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cleanbot_slam.odometry_edges import decompose_motion
from cleanbot_tools.angles import wrap_angle


@dataclass(frozen=True)
class OdometryNoise:
    alpha1: float = 0.0  # rotation noise from rotation
    alpha2: float = 0.0  # rotation noise from translation
    alpha3: float = 0.0  # translation noise from translation
    alpha4: float = 0.0  # translation noise from rotation

    def __post_init__(self):
        if min(self.alpha1, self.alpha2, self.alpha3, self.alpha4) < 0:
            raise ValueError("odometry noise alphas must be non-negative")


def noisy_odometry_step(odom_pose, true_from, true_to, noise: OdometryNoise, rng: np.random.Generator):
    """Advance the odometry pose by the true motion true_from -> true_to, perturbed by the motion model."""
    heading = true_from[2]
    dx_world, dy_world = true_to[0] - true_from[0], true_to[1] - true_from[1]
    # The motion in the start pose's frame, split as the SLAM frontend's covariance splits it.
    rot1, translation, rot2 = decompose_motion(math.cos(heading) * dx_world + math.sin(heading) * dy_world,
                                               -math.sin(heading) * dx_world + math.cos(heading) * dy_world,
                                               true_to[2] - true_from[2])

    def sample(variance: float) -> float:
        return float(rng.normal(0.0, math.sqrt(variance))) if variance > 0 else 0.0

    a1, a2, a3, a4 = noise.alpha1, noise.alpha2, noise.alpha3, noise.alpha4
    rot1_hat = rot1 - sample(a1 * rot1**2 + a2 * translation**2)
    trans_hat = translation - sample(a3 * translation**2 + a4 * (rot1**2 + rot2**2))
    rot2_hat = rot2 - sample(a1 * rot2**2 + a2 * translation**2)
    x, y, theta = odom_pose
    x += trans_hat * math.cos(theta + rot1_hat)
    y += trans_hat * math.sin(theta + rot1_hat)
    return x, y, wrap_angle(theta + rot1_hat + rot2_hat)
