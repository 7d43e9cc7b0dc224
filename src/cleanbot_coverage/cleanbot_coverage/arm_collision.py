"""Collisions of the PR2 right arm's links (not only the sponge) with the scene.

The Euclidean graph checks the sponge along its edges (Sec. 4.1.2), which says nothing of the forearm, wrist and
gripper behind it: executed in the simulator, a Curvature-GTSP plan of the chair put an arm link into the toy car
or the chair seat at 11 % of its rows. Here the links' collision meshes of the same URDF (pinocchio's
GeometryModel, coal BVH models) are placed by the arm's forward kinematics (serial_chain, compiled) and tested
against the CollisionScene's parts; a bounding sphere per link against the parts' bounding boxes skips the pairs
that are far apart.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.serial_chain import link_poses_near_boxes
from cleanbot_models.pr2 import pr2_mesh_package_dir, pr2_urdf

# The links that move with the arm's joints beyond the shoulder (upper arm to fingertips); the shoulder pan and
# lift links stay beside the torso, far from anything the arm wipes.
ARM_LINK_PREFIXES = ("r_upper_arm", "r_elbow", "r_forearm", "r_wrist", "r_gripper")


class ArmCollision:
    """colliding_mask(joint rows) -> which rows put an arm link into a part of the scene; colliding_parts(q) names
    them. Joint rows are the 7 right-arm angles (Pr2RightArm order)."""

    def __init__(self, arm: Pr2RightArm, scene: CollisionScene, link_prefixes=ARM_LINK_PREFIXES):
        urdf = pr2_urdf()
        # The meshes are package://example-robot-data/... paths: the package folder is the share folder.
        geometry = pin.buildGeomFromUrdf(arm.model, str(urdf), pin.COLLISION,
                                         package_dirs=[str(pr2_mesh_package_dir())])
        self.arm, self.scene = arm, scene
        self.links = [g for g in geometry.geometryObjects if g.name.startswith(tuple(link_prefixes))]
        if not self.links:
            raise ValueError(f"the PR2 model has no collision geometry for links starting with {link_prefixes}")
        # Each mesh rides on one of the chain's joints at a fixed placement; serial_chain places them all and
        # tests their bounding spheres against the parts' boxes in one compiled call.
        if min(g.parentJoint for g in self.links) < 1:
            raise ValueError("an arm link's mesh is fixed to the robot's base, not to an arm joint")
        self._link_joint = np.array([g.parentJoint - 1 for g in self.links], np.int64)
        self._link_placement = np.array([g.placement.homogeneous for g in self.links])
        # A bounding sphere of every link's mesh, in the link's frame (the placement of geometry k).
        centres, radii = [], []
        for g in self.links:
            g.geometry.computeLocalAABB()
            box = g.geometry.aabb_local
            low, high = np.array(box.min_), np.array(box.max_)
            centres.append((low + high) / 2)
            radii.append(float(np.linalg.norm(high - low) / 2))
        self._centres, self._radii = np.array(centres), np.array(radii)

    def colliding_parts(self, q: np.ndarray) -> list[str]:
        """"link/part" names of every link that intersects a part at joints q."""
        return self._hits(q, first_only=False)

    def colliding_mask(self, joints: np.ndarray) -> np.ndarray:
        joints = np.asarray(joints, float).reshape(-1, 7)
        return np.array([bool(self._hits(q, first_only=True)) for q in joints], bool)

    def _hits(self, q: np.ndarray, first_only: bool) -> list[str]:
        chain, scene = self.arm._chain, self.scene
        poses = np.empty((len(self.links), 4, 4))
        near = np.zeros((len(self.links), len(scene.names)), np.bool_)
        link_poses_near_boxes(np.asarray(q, float), chain.placement_rotation, chain.placement_translation, chain.axis,
                              self.arm.world_from_base, self._link_joint, self._link_placement, self._centres,
                              self._radii, scene.box_low, scene.box_high, poses, near)
        hits = []
        for link in np.flatnonzero(near.any(axis=1)):
            pose = poses[link]
            for name in self.scene.colliding(self.links[link].geometry, pose[:3, :3], pose[:3, 3],
                                             np.flatnonzero(near[link])):
                hits.append(f"{self.links[link].name.rsplit('_', 1)[0]}/{name}")
                if first_only:
                    return hits
        return hits
