"""Recent wheel-odometry poses, interpolated at a camera frame's time (frames and odometry are not stamped
together: the simulator gives odometry at 90 Hz, the TUM Pioneer bags at about 10 Hz)."""
from __future__ import annotations

import bisect

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


class OdometryBuffer:
    def __init__(self, max_samples: int = 2000):
        self._stamps: list[float] = []
        self._poses: list[np.ndarray] = []
        self._max = max_samples

    def add(self, stamp_s: float, pose: np.ndarray) -> None:
        if self._stamps and stamp_s <= self._stamps[-1]:
            if stamp_s == self._stamps[-1]:
                self._poses[-1] = pose
            return   # older than what we have: a replay restarted or a duplicate; keep time monotonic
        self._stamps.append(float(stamp_s))
        self._poses.append(np.asarray(pose, dtype=float))
        if len(self._stamps) > self._max:
            del self._stamps[0], self._poses[0]

    def __len__(self) -> int:
        return len(self._stamps)

    def at(self, stamp_s: float, max_gap_s: float) -> np.ndarray | None:
        """Pose at `stamp_s`: interpolated between the samples around it (translation linear, rotation slerp),
        or the nearest sample when it is at most `max_gap_s` away; None otherwise."""
        if not self._stamps:
            return None
        k = bisect.bisect_left(self._stamps, stamp_s)
        if k < len(self._stamps) and self._stamps[k] == stamp_s:
            return self._poses[k].copy()
        if 0 < k < len(self._stamps):
            t0, t1 = self._stamps[k - 1], self._stamps[k]
            if t1 - t0 <= 2 * max_gap_s:
                w = (stamp_s - t0) / (t1 - t0)
                a, b = self._poses[k - 1], self._poses[k]
                pose = np.eye(4)
                pose[:3, 3] = (1 - w) * a[:3, 3] + w * b[:3, 3]
                pose[:3, :3] = Slerp([0.0, 1.0], Rotation.from_matrix([a[:3, :3], b[:3, :3]]))(w).as_matrix()
                return pose
        nearest = min(
            (i for i in (k - 1, k) if 0 <= i < len(self._stamps)), key=lambda i: abs(self._stamps[i] - stamp_s)
        )
        return self._poses[nearest].copy() if abs(self._stamps[nearest] - stamp_s) <= max_gap_s else None
