"""Odometry edges for the pose graph (thesis Sec. 3.2.4): wheel odometry between two frames, moved into the
camera's optical frame through the calibrated extrinsics, with a covariance from the odometry motion model.

The motion model is cleanbot_models.odometry_motion_model, the one the simulator's noise follows (Probabilistic
Robotics ch. 5.4). A floor robot does not move in z, roll and pitch; those get a small fixed deviation instead of
zero so the information stays finite, and every deviation has a floor so a robot standing still is not infinitely
certain (motion_covariance).
"""
from __future__ import annotations

import numpy as np

from cleanbot_models.odometry_motion_model import OdometryMotionModel, motion_covariance
from cleanbot_slam.pose_graph import KIND_ODOMETRY, Edge
from cleanbot_slam.rigid import adjoint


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
