"""The vacuum robot's frames (REP-105 / REP-103): base_link on the floor at the robot centre, a camera_link
with its optical frame (z forward, x right, y down), and the laser's scan plane."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import TransformStamped
from scipy.spatial.transform import Rotation

from cleanbot_tools.transforms import matrix_transform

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
