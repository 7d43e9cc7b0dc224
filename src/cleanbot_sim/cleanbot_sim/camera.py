"""The simulated RGB-D camera: pinhole intrinsics, pybullet matrices built from them, metric depth.

Conventions: REP-103 optical frame (x right, y down, z forward); pixel (u, v) is the centre of column u and row
v from the top-left, so a point (X, Y, Z) in the optical frame lands at u = fx X / Z + cx, v = fy Y / Z + cy.
The projection matrix below is built from exactly these intrinsics, so camera_info tells the truth.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# OpenGL's camera looks along -z with y up; the optical frame looks along +z with y down.
_OPTICAL_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class CameraIntrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_vertical_fov(cls, width: int, height: int, fov_y_deg: float) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre; fy = (H/2) / tan(fov_y/2)."""
        if width < 1 or height < 1 or not 1.0 <= fov_y_deg < 179.0:
            raise ValueError(f"camera needs a positive size and a field of view in [1, 179) deg, got "
                             f"{width}x{height}, {fov_y_deg} deg")
        focal = (height / 2.0) / math.tan(math.radians(fov_y_deg) / 2.0)
        return cls(width, height, focal, focal, width / 2.0 - 0.5, height / 2.0 - 0.5)

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, points_optical: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of points (N, 3) in the optical frame."""
        points = np.asarray(points_optical, dtype=float).reshape(-1, 3)
        return np.stack([self.fx * points[:, 0] / points[:, 2] + self.cx,
                         self.fy * points[:, 1] / points[:, 2] + self.cy], axis=1)


def projection_matrix(k: CameraIntrinsics, near_m: float, far_m: float) -> list[float]:
    """The OpenGL projection of these intrinsics, column-major as pybullet takes it."""
    w, h = k.width, k.height
    projection = np.zeros((4, 4))
    projection[0, 0] = 2.0 * k.fx / w
    projection[0, 2] = 1.0 - 2.0 * (k.cx + 0.5) / w
    projection[1, 1] = 2.0 * k.fy / h
    projection[1, 2] = 2.0 * (k.cy + 0.5) / h - 1.0
    projection[2, 2] = -(far_m + near_m) / (far_m - near_m)
    projection[2, 3] = -2.0 * far_m * near_m / (far_m - near_m)
    projection[3, 2] = -1.0
    return projection.T.ravel().tolist()


def view_matrix(world_from_optical: np.ndarray) -> list[float]:
    """World -> OpenGL camera transform of an optical-frame pose, column-major as pybullet takes it."""
    world_from_gl = np.asarray(world_from_optical, dtype=float) @ _OPTICAL_TO_GL
    return np.linalg.inv(world_from_gl).T.ravel().tolist()


def metric_depth(depth_buffer: np.ndarray, near_m: float, far_m: float) -> np.ndarray:
    """Depth in metres from OpenGL's [0, 1] depth buffer; NaN where nothing was hit (REP-118)."""
    buffer = np.asarray(depth_buffer, dtype=np.float64)
    depth = far_m * near_m / (far_m - (far_m - near_m) * buffer)
    depth[buffer >= 1.0 - 1e-7] = np.nan
    return depth.astype(np.float32)
