"""The odometry motion model (Probabilistic Robotics, Thrun et al., ch. 5.4): the one model of wheel odometry in
cleanbot. The simulator samples its odometry noise from it, the SLAM frontend gives its odometry edges its
covariance, and a localiser's particles move by its samples, so all three mean the same alpha1..alpha4.

A planar motion between two poses is split into a rotation, a translation and a rotation (rot1, trans, rot2); each
part gets zero-mean Gaussian noise whose variance grows with the motion:
    var(rot1) = alpha1 rot1^2 + alpha2 trans^2
    var(trans) = alpha3 trans^2 + alpha4 (rot1^2 + rot2^2)
    var(rot2) = alpha1 rot2^2 + alpha2 trans^2
With all alphas zero the odometry equals the true motion exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cleanbot_models.planar import wrap_angle, wrap_angles


@dataclass(frozen=True)
class OdometryMotionModel:
    """alpha1..alpha4 of the model; the deviations below them shape the 6-D covariance of a floor robot's motion
    (motion_covariance) and do not enter the sampling."""
    alpha1: float = 0.05   # rotation variance from rotation (rad^2 per rad^2)
    alpha2: float = 0.01   # rotation variance from translation (rad^2 per m^2)
    alpha3: float = 0.05   # translation variance from translation (m^2 per m^2)
    alpha4: float = 0.01   # translation variance from rotation (m^2 per rad^2)
    min_translation_sigma_m: float = 0.002
    min_rotation_sigma_rad: float = 0.002
    planar_sigma_m: float = 0.01      # z of a floor robot
    planar_sigma_rad: float = 0.01    # roll and pitch of a floor robot

    def __post_init__(self):
        values = (self.alpha1, self.alpha2, self.alpha3, self.alpha4)
        if min(values) < 0 or not all(math.isfinite(v) for v in values):
            raise ValueError("odometry motion model alphas must be finite and non-negative")
        if min(self.min_translation_sigma_m, self.min_rotation_sigma_rad, self.planar_sigma_m,
               self.planar_sigma_rad) <= 0:
            raise ValueError("odometry deviations must be positive")

    @classmethod
    def with_alphas(cls, alpha1: float, alpha2: float, alpha3: float, alpha4: float) -> OdometryMotionModel:
        return cls(float(alpha1), float(alpha2), float(alpha3), float(alpha4))

    def variances(self, rot1: float, translation: float, rot2: float) -> tuple[float, float, float]:
        """The variances of rot1, trans and rot2 for this motion (module docstring)."""
        a1, a2, a3, a4 = self.alpha1, self.alpha2, self.alpha3, self.alpha4
        return (a1 * rot1**2 + a2 * translation**2,
                a3 * translation**2 + a4 * (rot1**2 + rot2**2),
                a1 * rot2**2 + a2 * translation**2)


NOISE_FREE = OdometryMotionModel(0.0, 0.0, 0.0, 0.0)


def decompose_motion(dx: float, dy: float, dyaw: float) -> tuple[float, float, float]:
    """(rot1, trans, rot2) of a planar motion given in the start pose's frame; backwards driving gives a negative
    translation so the rotations stay small."""
    translation = math.hypot(dx, dy)
    rot1 = math.atan2(dy, dx) if translation > 1e-9 else 0.0
    if abs(rot1) > math.pi / 2:
        rot1, translation = wrap_angle(rot1 - math.pi), -translation
    return rot1, translation, wrap_angle(dyaw - rot1)


def decompose_planar_motion(pose_from, pose_to) -> tuple[float, float, float]:
    """(rot1, trans, rot2) of the motion between two planar poses (x, y, yaw) in one frame."""
    heading = pose_from[2]
    dx_world, dy_world = pose_to[0] - pose_from[0], pose_to[1] - pose_from[1]
    return decompose_motion(math.cos(heading) * dx_world + math.sin(heading) * dy_world,
                            -math.sin(heading) * dx_world + math.cos(heading) * dy_world,
                            pose_to[2] - pose_from[2])


def planar_increment(base_from: np.ndarray, base_to: np.ndarray) -> tuple[float, float, float]:
    """(rot1, trans, rot2) of the motion base_from -> base_to (4x4 poses of base_link in odom)."""
    relative = np.linalg.inv(base_from) @ base_to
    return decompose_motion(relative[0, 3], relative[1, 3], math.atan2(relative[1, 0], relative[0, 0]))


def sample_odometry_step(odom_pose, true_from, true_to, model: OdometryMotionModel, rng: np.random.Generator):
    """Advance the planar pose odom_pose by the true motion true_from -> true_to, perturbed by the model: the
    simulator's odometry (its odometry frame drifts from the truth). A part whose variance is zero draws no random
    number, so a robot standing still leaves the simulator's random stream where it was."""
    rot1, translation, rot2 = decompose_planar_motion(true_from, true_to)
    noise = np.array([float(rng.normal(0.0, math.sqrt(v))) if v > 0 else 0.0
                      for v in model.variances(rot1, translation, rot2)])
    x, y, theta = _apply_noisy_motion(np.asarray(odom_pose, float)[None, :], rot1, translation, rot2, noise[None, :])[0]
    return float(x), float(y), float(theta)


def sample_odometry_motion(poses: np.ndarray, odom_from, odom_to, model: OdometryMotionModel,
                           rng: np.random.Generator) -> np.ndarray:
    """The sample motion model of Probabilistic Robotics (Table 5.6) for many poses at once: every row (x, y, yaw)
    of poses moved by the odometry's motion odom_from -> odom_to, each with its own noise; a localiser's particle
    update. Returns a new (N, 3) array."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    rot1, translation, rot2 = decompose_planar_motion(odom_from, odom_to)
    sigmas = np.sqrt(model.variances(rot1, translation, rot2))
    noise = rng.normal(0.0, 1.0, (len(poses), 3)) * sigmas
    return _apply_noisy_motion(poses, rot1, translation, rot2, noise)


def move_by_odometry(pose, odom_from, odom_to) -> tuple[float, float, float]:
    """pose (x, y, yaw) moved by the odometry's motion odom_from -> odom_to without noise: a pose estimate carried
    forward by dead reckoning until the next estimate comes (the path follower between two localiser updates)."""
    rot1, translation, rot2 = decompose_planar_motion(odom_from, odom_to)
    x, y, theta = _apply_noisy_motion(np.asarray(pose, float)[None, :], rot1, translation, rot2, np.zeros((1, 3)))[0]
    return float(x), float(y), float(theta)


def _apply_noisy_motion(poses: np.ndarray, rot1: float, translation: float, rot2: float,
                        noise: np.ndarray) -> np.ndarray:
    """poses (N, 3) moved by (rot1, trans, rot2) less the noise (N, 3) of each part: the one place the model's
    motion is applied (the simulator's odometry and the particles alike)."""
    rot1_hat = rot1 - noise[:, 0]
    trans_hat = translation - noise[:, 1]
    rot2_hat = rot2 - noise[:, 2]
    heading = poses[:, 2] + rot1_hat
    moved = np.empty_like(poses)
    moved[:, 0] = poses[:, 0] + trans_hat * np.cos(heading)
    moved[:, 1] = poses[:, 1] + trans_hat * np.sin(heading)
    moved[:, 2] = wrap_angles(heading + rot2_hat)
    return moved


def motion_covariance(base_from: np.ndarray, base_to: np.ndarray, model: OdometryMotionModel) -> np.ndarray:
    """6x6 covariance of the relative base motion as a perturbation in the `to` frame, in the
    (x, y, z, roll, pitch, yaw) order of the pose-graph edges: the model's variances of (rot1, trans, rot2) carried
    to (x, y, yaw) by the Jacobian, plus the floors and the fixed out-of-plane deviations of a floor robot."""
    rot1, trans, rot2 = planar_increment(base_from, base_to)
    variances = np.diag(model.variances(rot1, trans, rot2))
    # (x, y, yaw) of the increment in the `from` frame = (t cos r1, t sin r1, r1 + r2); Jacobian wrt (r1, t, r2).
    jacobian = np.array([[-trans * math.sin(rot1), math.cos(rot1), 0.0],
                         [trans * math.cos(rot1), math.sin(rot1), 0.0],
                         [1.0, 0.0, 1.0]])
    planar = jacobian @ variances @ jacobian.T
    # Into the `to` frame: the translation error is rotated by the increment's yaw.
    yaw = rot1 + rot2
    rotate = np.array([[math.cos(yaw), math.sin(yaw), 0.0], [-math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    planar = rotate @ planar @ rotate.T
    covariance = np.zeros((6, 6))
    xy_yaw = np.ix_([0, 1, 5], [0, 1, 5])
    covariance[xy_yaw] = planar
    covariance[0, 0] += model.min_translation_sigma_m**2
    covariance[1, 1] += model.min_translation_sigma_m**2
    covariance[5, 5] += model.min_rotation_sigma_rad**2
    covariance[2, 2] = model.planar_sigma_m**2
    covariance[3, 3] = covariance[4, 4] = model.planar_sigma_rad**2
    return covariance
