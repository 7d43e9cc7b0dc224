"""The vacuum robot's frames (REP-105 / REP-103): base_link on the floor at the robot centre, a camera_link
with its optical frame (z forward, x right, y down), and the laser's scan plane."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import TransformStamped
from scipy.spatial.transform import Rotation

# camera_link (x forward, y left, z up) -> optical frame (z forward, x right, y down).
LINK_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class RobotFrames:
    odom: str = "odom"
    base: str = "base_link"
    camera_link: str = "camera_link"
    optical: str = "camera_rgb_optical_frame"
    laser: str = "laser"
    camera_x_m: float = 0.12
    camera_z_m: float = 0.30
    camera_pitch_rad: float = 0.0
    laser_z_m: float = 0.15

    def base_from_camera_link(self) -> np.ndarray:
        matrix = np.eye(4)
        matrix[:3, :3] = Rotation.from_euler("y", self.camera_pitch_rad).as_matrix()
        matrix[:3, 3] = (self.camera_x_m, 0.0, self.camera_z_m)
        return matrix

    @staticmethod
    def camera_link_from_optical() -> np.ndarray:
        matrix = np.eye(4)
        matrix[:3, :3] = LINK_FROM_OPTICAL
        return matrix

    def base_from_optical(self) -> np.ndarray:
        return self.base_from_camera_link() @ self.camera_link_from_optical()

    def world_from_optical(self, pose) -> np.ndarray:
        """Pose of the camera's optical frame in the map for the robot at (x, y, yaw)."""
        x, y, yaw = pose
        world_from_base = np.eye(4)
        world_from_base[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
        world_from_base[:3, 3] = (x, y, 0.0)
        return world_from_base @ self.base_from_optical()

    def static_transforms(self, stamp) -> list[TransformStamped]:
        laser = np.eye(4)
        laser[2, 3] = self.laser_z_m
        return [matrix_transform(self.base_from_camera_link(), stamp, self.base, self.camera_link),
                matrix_transform(self.camera_link_from_optical(), stamp, self.camera_link, self.optical),
                matrix_transform(laser, stamp, self.base, self.laser)]


def matrix_transform(matrix: np.ndarray, stamp, parent: str, child: str) -> TransformStamped:
    """A 4x4 homogeneous transform as TransformStamped (parent -> child)."""
    msg = TransformStamped()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, parent, child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (float(v) for v in matrix[:3, 3])
    qx, qy, qz, qw = Rotation.from_matrix(matrix[:3, :3]).as_quat()
    msg.transform.rotation.x, msg.transform.rotation.y = float(qx), float(qy)
    msg.transform.rotation.z, msg.transform.rotation.w = float(qz), float(qw)
    if not math.isclose(float(np.linalg.det(matrix[:3, :3])), 1.0, abs_tol=1e-9):
        raise ValueError(f"transform {parent} -> {child} is not a rotation")
    return msg
