"""The sponge swept over the surface against the scene: the collision check of an edge of the Euclidean graph
(thesis Sec. 4.1.2: "an edge is only added if the end effector can move along it without collisions") and of every
sponge pose the executed motion passes through.

The sponge is checked as a box the size of its face and thickness, lifted tool_clearance_m off the surface: on a
face the sponge rests on, that clearance is what separates touching (wiping) from passing through.
"""
from __future__ import annotations

import math
from typing import Protocol

import coal
import numpy as np

from cleanbot_coverage.arm_kinematics import Pr2RightArm, surface_tool_pose
from cleanbot_coverage.collision_scene import CollisionScene


class SweepSteps(Protocol):
    """What the sweep needs of its parameters (euclidean_graph.GraphParameters carries them): the lift of the
    checked box off the surface, and the largest move and turn between two checked poses."""
    tool_clearance_m: float
    sweep_step_m: float
    sweep_step_rad: float


class SpongeSweep:
    """The sponge as a coal box (face size x thickness), and the check of a straight move over the surface."""

    def __init__(self, arm: Pr2RightArm, scene: CollisionScene, parameters: SweepSteps):
        sponge = arm.sponge
        self.scene, self.parameters = scene, parameters
        self.box = coal.Box(sponge.face_size[0], sponge.face_size[1], sponge.thickness_m)
        # The box's centre, in the face frame: behind the face (face z points into the surface), lifted.
        self._centre_in_face = np.array([0.0, 0.0, -(sponge.thickness_m / 2 + parameters.tool_clearance_m)])
        self._reach = 0.5 * math.hypot(sponge.face_size[0], sponge.face_size[1], sponge.thickness_m) \
            + parameters.tool_clearance_m

    def poses(self, start_point, start_normal, end_point, end_normal) -> list[np.ndarray] | None:
        """Sponge poses along the straight edge (travel direction fixed, normal blended linearly), steps no longer
        than sweep_step_m nor turning more than sweep_step_rad; None when the normals are opposite."""
        start_point, end_point = np.asarray(start_point, float), np.asarray(end_point, float)
        travel = end_point - start_point
        turn = math.acos(np.clip(np.dot(start_normal, end_normal), -1.0, 1.0))
        steps = max(1, math.ceil(np.linalg.norm(travel) / self.parameters.sweep_step_m),
                    math.ceil(turn / self.parameters.sweep_step_rad))
        poses = []
        for t in np.linspace(0.0, 1.0, steps + 1):
            normal = (1 - t) * np.asarray(start_normal) + t * np.asarray(end_normal)
            if np.linalg.norm(normal) < 1e-6:
                return None
            try:
                poses.append(surface_tool_pose(start_point + t * travel, normal, travel))
            except ValueError:   # travelling along the normal: not a move over the surface
                return None
        return poses

    def collides(self, start_point, start_normal, end_point, end_normal) -> bool:
        """Whether the sponge, swept along the straight edge (poses), intersects a part of the scene."""
        poses = self.poses(start_point, start_normal, end_point, end_normal)
        if poses is None:
            return True
        centres = np.array([pose[:3, :3] @ self._centre_in_face + pose[:3, 3] for pose in poses])
        candidates = self.scene.near(centres.min(axis=0) - self._reach, centres.max(axis=0) + self._reach)
        if len(candidates) == 0:
            return False
        return any(self.scene.colliding(self.box, pose[:3, :3], centre, candidates)
                   for pose, centre in zip(poses, centres))

    def colliding_mask(self, poses: np.ndarray) -> np.ndarray:
        """Which of the sponge face poses (n, 4, 4) intersect a part of the scene: coal is asked only about the
        pose-part pairs whose bounding boxes overlap (a pose near a surface is near one or two parts)."""
        poses = np.asarray(poses, float).reshape(-1, 4, 4)
        colliding = np.zeros(len(poses), bool)
        if len(poses) == 0 or len(self.scene.names) == 0:
            return colliding
        centres = np.einsum("nij,j->ni", poses[:, :3, :3], self._centre_in_face) + poses[:, :3, 3]
        overlap = self.scene.near_each(centres - self._reach, centres + self._reach)
        for k in np.flatnonzero(overlap.any(axis=1)):
            colliding[k] = bool(self.scene.colliding(self.box, poses[k, :3, :3], centres[k],
                                                     np.flatnonzero(overlap[k])))
        return colliding

    def pose_collides(self, pose: np.ndarray) -> list[str]:
        """Names of the parts the sponge at this face pose intersects."""
        centre = pose[:3, :3] @ self._centre_in_face + pose[:3, 3]
        return self.scene.colliding(self.box, pose[:3, :3], centre)
