"""A tree of fixed frames (the robot's extrinsics from /tf_static or a bag's /tf): look up the pose of one
frame in another by walking parent links. Moving frames (odom -> base_link) are not kept here."""
from __future__ import annotations

import numpy as np


class TransformTree:
    def __init__(self):
        self._parent: dict[str, tuple[str, np.ndarray]] = {}   # child -> (parent, pose of child in parent)

    def set(self, parent: str, child: str, parent_from_child: np.ndarray) -> None:
        parent, child = parent.lstrip("/"), child.lstrip("/")
        if parent == child:
            raise ValueError(f"transform from '{parent}' to itself")
        self._parent[child] = (parent, np.asarray(parent_from_child, dtype=float))

    def _to_root(self, frame: str) -> dict[str, np.ndarray]:
        """{f: pose of `frame` in f} for `frame` and every frame above it."""
        poses, pose = {frame: np.eye(4)}, np.eye(4)
        while frame in self._parent:
            frame, parent_from_child = self._parent[frame]
            if frame in poses:
                raise ValueError(f"the transforms form a cycle through '{frame}'")
            pose = parent_from_child @ pose
            poses[frame] = pose
        return poses

    def lookup(self, target: str, source: str) -> np.ndarray | None:
        """Pose of `source` in `target` (target_from_source), None when the two are not connected."""
        target, source = target.lstrip("/"), source.lstrip("/")
        up_source, up_target = self._to_root(source), self._to_root(target)
        common = [f for f in up_source if f in up_target]
        if not common:
            return None
        root = common[0]
        # up_*[root] is the pose of the start frame in `root`.
        return np.linalg.inv(up_target[root]) @ up_source[root]
