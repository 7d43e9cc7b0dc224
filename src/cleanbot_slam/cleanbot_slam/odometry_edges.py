"""Odometry edges for the pose graph (thesis Sec. 3.2.4): wheel odometry between two frames, moved into the
camera's optical frame through the calibrated extrinsics, with a covariance from the odometry motion model.

The motion model is the one the simulator's noise follows (Probabilistic Robotics ch. 5.4): the planar increment
is split into rotation, translation, rotation, each with a variance that grows with the motion (alpha1..alpha4).
A floor robot does not move in z, roll and pitch; those get a small fixed deviation instead of zero so the
information stays finite, and every deviation has a floor so a robot standing still is not infinitely certain.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cleanbot_slam.pose_graph import KIND_ODOMETRY, Edge
from cleanbot_slam.rigid import adjoint
from cleanbot_tools.angles import wrap_angle


@dataclass(frozen=True)
class OdometryMotionModel:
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


def decompose_motion(dx: float, dy: float, dyaw: float) -> tuple[float, float, float]:
    """(rot1, trans, rot2) of a planar motion given in the start pose's frame (the odometry motion model);
    backwards driving gives a negative translation so the rotations stay small. The simulator's odometry noise
    and the SLAM covariance both use this one decomposition."""
    translation = math.hypot(dx, dy)
    rot1 = math.atan2(dy, dx) if translation > 1e-9 else 0.0
    if abs(rot1) > math.pi / 2:
        rot1, translation = wrap_angle(rot1 - math.pi), -translation
    return rot1, translation, wrap_angle(dyaw - rot1)


def planar_increment(base_from: np.ndarray, base_to: np.ndarray) -> tuple[float, float, float]:
    """(rot1, trans, rot2) of the motion base_from -> base_to (poses of base_link in odom)."""
    relative = np.linalg.inv(base_from) @ base_to
    return decompose_motion(relative[0, 3], relative[1, 3], math.atan2(relative[1, 0], relative[0, 0]))


def motion_covariance(base_from: np.ndarray, base_to: np.ndarray, model: OdometryMotionModel) -> np.ndarray:
    """6x6 covariance of the relative base motion as a perturbation in the `to` frame, in the
    (x, y, z, roll, pitch, yaw) order of the pose-graph edges."""
    rot1, trans, rot2 = planar_increment(base_from, base_to)
    variances = np.diag([model.alpha1 * rot1**2 + model.alpha2 * trans**2,
                         model.alpha3 * trans**2 + model.alpha4 * (rot1**2 + rot2**2),
                         model.alpha1 * rot2**2 + model.alpha2 * trans**2])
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


def odometry_edge(from_id: int, to_id: int, base_from: np.ndarray, base_to: np.ndarray,
                  base_from_camera: np.ndarray, model: OdometryMotionModel) -> Edge:
    """The edge between two camera vertices implied by wheel odometry (Sec. 3.2.4).

    base_from / base_to: 4x4 poses of base_link in odom at the two frames; base_from_camera: pose of the camera's
    optical frame in base_link (the extrinsics). The camera motion is X^-1 B X with B the base motion, so a
    right perturbation xi_b of B becomes Ad_{X^-1} xi_b of the camera motion.
    """
    extrinsics_inverse = np.linalg.inv(base_from_camera)
    relative_base = np.linalg.inv(base_from) @ base_to
    relative_camera = extrinsics_inverse @ relative_base @ base_from_camera
    ad = adjoint(extrinsics_inverse)
    covariance = ad @ motion_covariance(base_from, base_to, model) @ ad.T
    information = np.linalg.inv(covariance)
    return Edge(from_id, to_id, relative_camera, 0.5 * (information + information.T), KIND_ODOMETRY, 0)
