"""The pinhole camera of every RGB-D view (REP-103 optical frame: x right, y down, z forward): its intrinsics, and
the one back-projection of a depth image into 3D points, for the SLAM maps and the table cleaner alike."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PinholeIntrinsics:
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self):
        # A NaN focal length made every later frame take seconds and fail (issue 13): refused where it is made.
        for name in ("fx", "fy"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"focal length {name} must be finite and positive, got {value}")
        for name in ("cx", "cy"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"principal point {name} must be finite, got {getattr(self, name)}")


def frame_points(depth_m: np.ndarray, rgb: np.ndarray, k: PinholeIntrinsics, max_depth_m: float = 4.0,
                 stride: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """3D points (optical frame) and their colours (0..1) of every stride-th pixel with a valid depth (finite,
    positive, at most max_depth_m)."""
    v, u = np.mgrid[0:depth_m.shape[0]:stride, 0:depth_m.shape[1]:stride]
    z = depth_m[v, u]
    valid = np.isfinite(z) & (z > 0) & (z <= max_depth_m)
    u, v, z = u[valid], v[valid], z[valid]
    points = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=1)
    return points, rgb[v, u].astype(np.float64) / 255.0
