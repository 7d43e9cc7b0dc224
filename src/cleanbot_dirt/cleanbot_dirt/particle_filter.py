"""The particle set of Monte Carlo localisation (Probabilistic Robotics, Table 8.2): planar poses with log weights,
moved by the odometry motion model (cleanbot_models.odometry_motion_model, the simulator's noise model), weighted
by a range model (likelihood_field) and resampled by low-variance sampling when the effective sample size falls
below a share of the particles (nav2_amcl resamples every resample_interval updates instead). The joint pose and
dirt filter of thesis ch. 7 builds on the same set.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cleanbot_models.odometry_motion_model import OdometryMotionModel, sample_odometry_motion
from cleanbot_models.planar import wrap_angles

DEFAULT_PARTICLES = 500
# Resample when the effective sample size drops below this share of the particles (Doucet et al.'s usual 1/2).
DEFAULT_RESAMPLE_BELOW = 0.5


@dataclass
class ParticleSet:
    """poses (K, 3): x, y, yaw in the map frame; log_weights (K,): normalised so that the weights sum to 1."""
    poses: np.ndarray
    log_weights: np.ndarray | None = None

    def __post_init__(self):
        self.poses = np.array(self.poses, float).reshape(-1, 3)
        if len(self.poses) == 0:
            raise ValueError("a particle set needs at least one particle")
        if not np.isfinite(self.poses).all():
            raise ValueError("particle poses must be finite")
        if self.log_weights is None:
            self.log_weights = np.full(len(self.poses), -math.log(len(self.poses)))
        self.log_weights = np.asarray(self.log_weights, float).reshape(-1)
        if len(self.log_weights) != len(self.poses):
            raise ValueError(f"{len(self.log_weights)} weights for {len(self.poses)} particles")
        self._normalise()

    @classmethod
    def gaussian(cls, mean, covariance, count: int = DEFAULT_PARTICLES,
                 rng: np.random.Generator | None = None) -> ParticleSet:
        """count particles drawn around mean (x, y, yaw) with the 3x3 covariance (an initial pose, as
        nav2_amcl's initialpose)."""
        rng = np.random.default_rng() if rng is None else rng
        mean = np.asarray(mean, float).reshape(3)
        covariance = np.asarray(covariance, float).reshape(3, 3)
        if count < 1:
            raise ValueError(f"count must be at least 1, got {count}")
        if not np.allclose(covariance, covariance.T) or np.linalg.eigvalsh(covariance).min() < -1e-12:
            raise ValueError("the initial covariance must be symmetric positive semi-definite")
        poses = rng.multivariate_normal(mean, covariance, count, method="eigh")
        poses[:, 2] = wrap_angles(poses[:, 2])
        return cls(poses)

    @property
    def weights(self) -> np.ndarray:
        return np.exp(self.log_weights)

    def __len__(self) -> int:
        return len(self.poses)

    def _normalise(self) -> None:
        if not np.isfinite(self.log_weights).any():
            raise ValueError("every particle has zero weight")
        top = self.log_weights.max()
        self.log_weights = self.log_weights - (top + math.log(np.exp(self.log_weights - top).sum()))

    def predict(self, odom_from, odom_to, model: OdometryMotionModel, rng: np.random.Generator) -> None:
        """Move every particle by the odometry's motion odom_from -> odom_to (x, y, yaw in the odometry frame),
        each with its own noise (the sample motion model)."""
        self.poses = sample_odometry_motion(self.poses, odom_from, odom_to, model, rng)

    def weigh(self, log_likelihoods: np.ndarray) -> None:
        """Multiply the weights by the measurement's likelihoods (given as logs, one per particle). A measurement
        no particle explains at all (every likelihood zero) changes nothing: it carries no information to
        tell the particles apart, and a rejected input must change nothing."""
        log_likelihoods = np.asarray(log_likelihoods, float).reshape(-1)
        if len(log_likelihoods) != len(self.poses):
            raise ValueError(f"{len(log_likelihoods)} likelihoods for {len(self.poses)} particles")
        if np.isnan(log_likelihoods).any():
            raise ValueError("a likelihood is NaN")
        combined = self.log_weights + log_likelihoods
        if not np.isfinite(combined).any():
            return
        self.log_weights = combined
        self._normalise()

    def effective_sample_size(self) -> float:
        """1 / sum(w^2): K for equal weights, 1 when one particle holds all the weight."""
        return float(1.0 / np.sum(self.weights ** 2))

    def resample(self, rng: np.random.Generator) -> np.ndarray:
        """Low-variance (systematic) resampling: one random offset, K evenly spaced pointers into the cumulative
        weights; afterwards every particle weighs 1/K. Returns each new particle's ancestor (an index into the old
        set), for state carried beside the poses (the joint filter's dirt)."""
        count = len(self.poses)
        pointers = (rng.uniform(0.0, 1.0 / count) + np.arange(count) / count)
        cumulative = np.cumsum(self.weights)
        cumulative[-1] = 1.0   # rounding must not leave a pointer beyond the last particle
        ancestors = np.searchsorted(cumulative, pointers, side="right")
        self.poses = self.poses[ancestors].copy()
        self.log_weights = np.full(count, -math.log(count))
        return ancestors

    def resample_if_degenerate(self, rng: np.random.Generator, below: float = DEFAULT_RESAMPLE_BELOW) -> bool:
        """Resample when the effective sample size is under `below` x K; True when it did."""
        if self.effective_sample_size() < below * len(self.poses):
            self.resample(rng)
            return True
        return False

    def mean_and_covariance(self) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean pose (the yaw as the circular mean) and the 3x3 covariance of (x, y, yaw) about it."""
        w = self.weights
        x, y = w @ self.poses[:, 0], w @ self.poses[:, 1]
        yaw = math.atan2(w @ np.sin(self.poses[:, 2]), w @ np.cos(self.poses[:, 2]))
        mean = np.array([x, y, yaw])
        deviation = self.poses - mean
        deviation[:, 2] = wrap_angles(deviation[:, 2])
        return mean, (deviation * w[:, None]).T @ deviation
