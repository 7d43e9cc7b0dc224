"""Where a coverage path's joint motion goes: thesis Fig. 4.4, and the premise of the Curvature-GTSP (Sec. 4.2).

Fig. 4.4 compares the displacement of every joint along a TSP and a Joint-GTSP path: most of the Joint-GTSP's gain
is in the wrist roll. That joint turns the sponge about its normal, so Sec. 4.2 stands the sponge's rotation
(Eq. 4.5) in for it in the Curvature-GTSP's cost (Eq. 4.6). The stand-in is good on a path where the wrist roll
turns about as far as the sponge does (wrist_roll_per_sponge_rotation near 1). It is poor where the arm must turn
its wrist to hold the sponge still: near the wrist's straight pose (wrist flex near 0) the forearm roll and the
wrist roll turn against each other while the sponge keeps its orientation, which Eq. 4.6 counts as free.

    profile = joint_profile(graph, arm, plan.surface_paths, plan.options.task_time_velocities(arm))
    profile.effort_by_joint()          Eq. 4.2 split by joint (rad)
    profile.time_by_joint()            Eq. 4.3 split by the joint that limits each leg (s)
    profile.cumulative_displacement()  Fig. 4.4's curves
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cleanbot_coverage.arm_kinematics import WRIST_ROLL_JOINT, Pr2RightArm
from cleanbot_coverage.arm_motion import ComponentPath
from cleanbot_coverage.euclidean_graph import EuclideanGraph
from cleanbot_coverage.joint_costs import joint_displacement, rotation_distance

FOREARM_ROLL_JOINT = "r_forearm_roll_joint"
WRIST_FLEX_JOINT = "r_wrist_flex_joint"


@dataclass(frozen=True)
class JointProfile:
    """Per leg of the paths (consecutive rows of one component; components are not joined): the displacement of
    every joint (Eq. 4.1), the leg's time (Eq. 4.3) and the joint that limits it, the sponge's rotation between the
    two planned poses (Eq. 4.5), the distance between the patch centres, and the smaller |wrist flex| of its ends."""
    joint_names: tuple[str, ...]
    displacement_rad: np.ndarray        # (L, J)
    leg_time_s: np.ndarray              # (L,)
    limiting_joint: np.ndarray          # (L,) index into joint_names
    sponge_rotation_rad: np.ndarray     # (L,)
    distance_m: np.ndarray              # (L,)
    wrist_flex_rad: np.ndarray          # (L,)

    def effort_by_joint(self) -> np.ndarray:
        return self.displacement_rad.sum(axis=0)

    def time_by_joint(self) -> np.ndarray:
        return np.bincount(self.limiting_joint, weights=self.leg_time_s, minlength=len(self.joint_names))

    def cumulative_displacement(self) -> np.ndarray:
        """(L + 1, J): each joint's displacement summed along the path from 0 (Fig. 4.4)."""
        return np.vstack([np.zeros(len(self.joint_names)), np.cumsum(self.displacement_rad, axis=0)])

    def joint(self, name: str) -> int:
        return self.joint_names.index(name)

    @property
    def wrist_roll_per_sponge_rotation(self) -> float:
        """How far the wrist roll turns per radian the sponge turns: near 1 where Eq. 4.6's rotation term measures
        the wrist roll's effort, the premise of Sec. 4.2."""
        rotation = float(self.sponge_rotation_rad.sum())
        roll = float(self.displacement_rad[:, self.joint(WRIST_ROLL_JOINT)].sum())
        return roll / rotation if rotation > 0 else float("inf") if roll > 0 else 1.0

    def wrist_effort_near_straight(self, below_rad: float) -> tuple[float, float]:
        """(forearm roll + wrist roll displacement on the legs whose wrist flex is within below_rad of straight,
        the sponge's rotation on those legs)."""
        near = self.wrist_flex_rad < below_rad
        rolls = [self.joint(FOREARM_ROLL_JOINT), self.joint(WRIST_ROLL_JOINT)]
        return float(self.displacement_rad[np.ix_(near, rolls)].sum()), float(self.sponge_rotation_rad[near].sum())


def joint_profile(graph: EuclideanGraph, arm: Pr2RightArm, paths: list[ComponentPath],
                  velocity_rad_s: np.ndarray | None = None) -> JointProfile:
    """The legs of `paths` (a plan's surface_paths) measured joint by joint; the time at velocity_rad_s per joint
    (Eq. 4.3's omega: a plan's options.task_time_velocities(arm); None: the URDF limits)."""
    names = tuple(arm.joint_names)
    flex = names.index(WRIST_FLEX_JOINT)
    continuous = arm.limits.continuous
    velocity = arm.limits.velocity_rad_s if velocity_rad_s is None else np.asarray(velocity_rad_s, float)
    displacement, rotation, distance, wrist_flex = [], [], [], []
    centres = graph.patches.centres
    for path in paths:
        if len(path.poses) < 2:
            continue
        joints = np.asarray(path.joints, float)
        displacement.append(joint_displacement(joints[:-1], joints[1:], continuous))
        rotations = np.array([graph.tool_pose(patch, direction)[:3, :3] for patch, direction in path.poses])
        rotation.append(rotation_distance(rotations[:-1], rotations[1:]))
        patches = np.array([patch for patch, _ in path.poses])
        distance.append(np.linalg.norm(centres[patches[1:]] - centres[patches[:-1]], axis=1))
        wrist_flex.append(np.minimum(np.abs(joints[:-1, flex]), np.abs(joints[1:, flex])))
    if not displacement:
        empty = np.zeros(0)
        return JointProfile(names, np.zeros((0, len(names))), empty, np.zeros(0, int), empty, empty, empty)
    displacement = np.vstack(displacement)
    per_joint_time = displacement / velocity     # Eq. 4.3 is the largest of these per leg
    return JointProfile(names, displacement, per_joint_time.max(axis=1), np.argmax(per_joint_time, axis=1),
                        np.concatenate(rotation), np.concatenate(distance), np.concatenate(wrist_flex))
