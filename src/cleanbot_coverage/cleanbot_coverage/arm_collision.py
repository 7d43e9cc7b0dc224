"""Collisions of the PR2 right arm's links (not only the sponge) with the scene.

The Euclidean graph checks the sponge along its edges (Sec. 4.1.2), which says nothing of the forearm, wrist and
gripper behind it: executed in the simulator, a Curvature-GTSP plan of the chair put an arm link into the toy car
or the chair seat at 11 % of its rows. Here the links' collision meshes of the same URDF (pinocchio's
GeometryModel, coal BVH models) are placed by the arm's forward kinematics and tested against the CollisionScene's
parts; a bounding sphere per link against the parts' bounding boxes skips the pairs that are far apart.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_sim.pr2 import pr2_urdf

if TYPE_CHECKING:   # euclidean_graph uses this module for the reachability of a patch
    from cleanbot_coverage.euclidean_graph import CollisionScene

# The links that move with the arm's joints beyond the shoulder (upper arm to fingertips); the shoulder pan and
# lift links stay beside the torso, far from anything the arm wipes.
ARM_LINK_PREFIXES = ("r_upper_arm", "r_elbow", "r_forearm", "r_wrist", "r_gripper")


class ArmCollision:
    """colliding_mask(joint rows) -> which rows put an arm link into a part of the scene; colliding_parts(q) names
    them. Joint rows are the 7 right-arm angles (Pr2RightArm order)."""

    def __init__(self, arm: Pr2RightArm, scene: CollisionScene, link_prefixes=ARM_LINK_PREFIXES):
        urdf = pr2_urdf()
        # The meshes are package://example-robot-data/... paths: the package folder is the share folder.
        geometry = pin.buildGeomFromUrdf(arm.model, str(urdf), pin.COLLISION, package_dirs=[str(urdf.parents[4])])
        self.arm, self.scene = arm, scene
        self.links = [g for g in geometry.geometryObjects if g.name.startswith(tuple(link_prefixes))]
        if not self.links:
            raise ValueError(f"the PR2 model has no collision geometry for links starting with {link_prefixes}")
        self._geometry, self._geometry_data = geometry, geometry.createData()
        self._indices = [geometry.getGeometryId(g.name) for g in self.links]
        # A bounding sphere of every link's mesh, in the link's frame (the placement of geometry k).
        self._sphere_centre, self._sphere_radius = [], []
        for g in self.links:
            g.geometry.computeLocalAABB()
            box = g.geometry.aabb_local
            low, high = np.array(box.min_), np.array(box.max_)
            self._sphere_centre.append((low + high) / 2)
            self._sphere_radius.append(float(np.linalg.norm(high - low) / 2))

    def _placements(self, q: np.ndarray) -> list[np.ndarray]:
        """World poses (4x4) of the checked link meshes at joints q."""
        arm = self.arm
        pin.updateGeometryPlacements(arm.model, arm.data, self._geometry, self._geometry_data,
                                     arm._pin_configuration(np.asarray(q, float)))
        return [arm.world_from_base @ self._geometry_data.oMg[k].homogeneous for k in self._indices]

    def colliding_parts(self, q: np.ndarray) -> list[str]:
        """"link/part" names of every link that intersects a part at joints q."""
        return self._hits(q, first_only=False)

    def colliding_mask(self, joints: np.ndarray) -> np.ndarray:
        joints = np.asarray(joints, float).reshape(-1, 7)
        return np.array([bool(self._hits(q, first_only=True)) for q in joints], bool)

    def _hits(self, q: np.ndarray, first_only: bool) -> list[str]:
        hits = []
        for link, pose, centre, radius in zip(self.links, self._placements(q), self._sphere_centre,
                                              self._sphere_radius):
            middle = pose[:3, :3] @ centre + pose[:3, 3]
            candidates = self.scene.near(middle - radius, middle + radius)
            if len(candidates) == 0:
                continue
            for name in self.scene.colliding(link.geometry, pose[:3, :3], pose[:3, 3], candidates):
                hits.append(f"{link.name.rsplit('_', 1)[0]}/{name}")
                if first_only:
                    return hits
        return hits
