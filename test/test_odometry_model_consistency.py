"""The SLAM frontend's odometry covariance agrees with the noise the simulator puts on its odometry: the
Mahalanobis distance of sampled odometry errors under the predicted covariance has the chi-square mean."""
import math

import numpy as np

from cleanbot_models.odometry_motion_model import OdometryMotionModel, sample_odometry_step
from cleanbot_sim.robot_frames import RobotFrames
from cleanbot_slam.odometry_edges import odometry_edge


def planar(x, y, yaw):
    m = np.eye(4)
    m[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    m[:2, 3] = (x, y)
    return m


def log_xyz_rpy(matrix):
    from scipy.spatial.transform import Rotation
    return np.concatenate([matrix[:3, 3], Rotation.from_matrix(matrix[:3, :3]).as_rotvec()])


def test_sampled_errors_match_the_predicted_covariance():
    alpha = 0.02
    noise = OdometryMotionModel.with_alphas(alpha, alpha, alpha, alpha)
    # Tiny floors so the motion model alone explains the planar errors; z/roll/pitch carry no error here.
    model = OdometryMotionModel(alpha, alpha, alpha, alpha, 1e-6, 1e-6, 1e-6, 1e-6)
    extrinsics = RobotFrames().base_from_optical()
    start, end = (0.0, 0.0, 0.0), (0.3, 0.1, 0.4)
    edge = odometry_edge(0, 1, planar(*start), planar(*end), extrinsics, model)
    rng = np.random.default_rng(0)
    distances = []
    for _ in range(4000):
        noisy = sample_odometry_step(start, start, end, noise, rng)
        measured = np.linalg.inv(extrinsics) @ planar(*noisy) @ extrinsics   # camera motion from noisy odometry
        error = log_xyz_rpy(np.linalg.inv(edge.relative) @ measured)
        distances.append(error @ edge.information @ error)
    # Three planar degrees of freedom vary; the chi-square mean is 3 (the linearisation costs a few percent).
    assert 2.7 < np.mean(distances) < 3.3
