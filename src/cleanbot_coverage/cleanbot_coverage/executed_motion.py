"""The one judge of an executed joint path: what the planner's figures say of its own motion (coverage_plan) and what
the coverage_planner node reports after the arm ran it.

A joint trajectory controller (the simulator's PR2 too, cleanbot_sim.pr2.Pr2.advance) moves in straight joint-space
lines between the rows it is given, and the joint states it reports are samples of such lines. The path is filled in
at the steps of the MotionParameters the plan was built with, so that a plan is judged as finely as it was checked:

- the sponge, every check_step_rad: its face poses against the scene (SpongeSweep, the graph's box-shaped sponge;
  Sec. 4.1.2 checks the end effector along every edge), and the length of its face's path (the Euclidean distance
  of Tables 4.1/4.2 for the whole motion);
- the arm's links, every arm_check_step_rad (ArmCollision; the thesis checks the end effector only);
- given target patches, which of them came onto the sponge face (touch.touched_patches): the coverage of the
  reachable surface (Sec. 4.1.2), counted against the patches the plan visits and against all targets.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import Pr2RightArm, wrapped_difference
from cleanbot_coverage.arm_motion import MotionParameters
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.touch import TouchCriterion, TouchReport, densify_joint_path, sponge_face_poses, touched_patches


@dataclass(frozen=True)
class TouchTargets:
    """The patches whose touches are counted: centres and outward normals (P, 3), and planned[i] (bool): the plan
    visits target i."""
    centres: np.ndarray
    normals: np.ndarray
    planned: np.ndarray


@dataclass(frozen=True)
class ExecutedMotionReport:
    """checked_pose_count sponge poses along the motion, colliding_pose_count of which intersect a part of the
    scene (sponge_parts names them); arm_checked_pose_count configurations checked for the arm's links,
    arm_colliding_pose_count of which put a link into a part (-1: links not checked; arm_parts: "link/part").
    sponge_distance_m: the length of the sponge face's path. touch: which targets the face touched (None
    without targets); planned_touched_count of the planned_count planned targets among them."""
    checked_pose_count: int
    colliding_pose_count: int
    sponge_parts: tuple[str, ...]
    arm_checked_pose_count: int
    arm_colliding_pose_count: int
    arm_parts: tuple[str, ...]
    sponge_distance_m: float
    touch: TouchReport | None = None
    planned_touched_count: int = 0
    planned_count: int = 0

    def describe(self) -> str:
        """One line: the touched patches (with targets) and the collisions of the sponge and of the arm's links."""
        words = []
        if self.touch is not None:
            planned_percent = 100 * self.planned_touched_count / max(1, self.planned_count)
            words.append(f"sponge touched {self.planned_touched_count} of {self.planned_count} planned patches "
                         f"({planned_percent:.1f}%), {self.touch.touched_count} of {len(self.touch.touched)} "
                         f"reachable ({100 * self.touch.touched_fraction:.1f}%)")
        collisions = (f"the sponge collided at {self.colliding_pose_count} of {self.checked_pose_count} executed "
                      f"poses ({', '.join(self.sponge_parts)})" if self.colliding_pose_count
                      else f"no collision of the sponge in {self.checked_pose_count} executed poses")
        if self.arm_colliding_pose_count > 0:
            collisions += (f"; an arm link collided at {self.arm_colliding_pose_count} of "
                           f"{self.arm_checked_pose_count} executed configurations ({', '.join(self.arm_parts)})")
        elif self.arm_colliding_pose_count == 0:
            collisions += f"; no collision of the arm's links in {self.arm_checked_pose_count} executed configurations"
        words.append(collisions)
        return "; ".join(words)


def judge_executed_motion(joints: np.ndarray, arm: Pr2RightArm, sweep: SpongeSweep,
                          arm_collision: ArmCollision | None, parameters: MotionParameters,
                          targets: TouchTargets | None = None) -> ExecutedMotionReport:
    """The checks of the module docstring on the joint path (N, 7) taken as straight joint-space lines between its
    rows, at the steps of `parameters` (the plan's own). arm_collision None: the links are not checked."""
    joints = np.asarray(joints, float).reshape(-1, 7)
    continuous = arm.limits.continuous
    faces = sponge_face_poses(arm, densify_joint_path(joints, continuous, parameters.check_step_rad))
    distance_m = float(np.linalg.norm(np.diff(faces[:, :3, 3], axis=0), axis=1).sum())
    colliding = sweep.colliding_mask(faces)
    # Names only of the poses the mask found colliding: the mask asks coal about the nearby parts alone.
    sponge_parts = sorted({name for face in faces[colliding] for name in sweep.pose_collides(face)})
    arm_rows = densify_joint_path(joints, continuous, parameters.arm_check_step_rad)
    if arm_collision is None:
        arm_colliding, arm_parts = -1, []
    else:
        arm_mask = arm_collision.colliding_mask(arm_rows)
        arm_colliding = int(arm_mask.sum())
        arm_parts = sorted({name for q in arm_rows[arm_mask] for name in arm_collision.colliding_parts(q)})
    touch, planned_touched, planned_count = None, 0, 0
    if targets is not None:
        touch = touched_patches(faces, targets.centres, targets.normals,
                                TouchCriterion(face_size_m=tuple(arm.sponge.face_size)))
        planned = np.asarray(targets.planned, bool)
        planned_touched, planned_count = int((touch.touched & planned).sum()), int(planned.sum())
    return ExecutedMotionReport(checked_pose_count=len(faces), colliding_pose_count=int(colliding.sum()),
                                sponge_parts=tuple(sponge_parts), arm_checked_pose_count=len(arm_rows),
                                arm_colliding_pose_count=arm_colliding, arm_parts=tuple(arm_parts),
                                sponge_distance_m=distance_m, touch=touch, planned_touched_count=planned_touched,
                                planned_count=planned_count)


def after_approach(recorded: np.ndarray, first_configuration: np.ndarray, tolerance_rad: float = 0.05) -> np.ndarray:
    """The recorded joint states (N, 7) from the first one within tolerance_rad of the plan's first configuration
    in every joint (to about one sample's move): the approach from wherever the arm was is not the plan's motion.
    All of them where none comes that close."""
    recorded = np.asarray(recorded, float).reshape(-1, 7)
    near_start = np.flatnonzero(np.abs(wrapped_difference(recorded, first_configuration)).max(axis=1) < tolerance_rad)
    return recorded[near_start[0]:] if len(near_start) else recorded


@dataclass(frozen=True)
class RecordGaps:
    """Gaps in a recorded stream of stamped states: count intervals longer than gap_factor times the median
    interval, the longest of which lasted longest_s."""
    count: int
    longest_s: float
    median_s: float

    def describe(self) -> str:
        return (f"{self.count} gaps in the joint states (longest {self.longest_s:.3f} s, the stream's interval "
                f"{self.median_s:.4f} s): states were lost on the way, and the motion across a gap is judged as "
                f"one straight joint-space line")


def record_gaps(stamps_s: np.ndarray, gap_factor: float = 3.0) -> RecordGaps:
    """The gaps of a recorded state stream (stamps in seconds, in the order heard). A subscriber that falls behind
    a keep-last publisher loses the states its history overwrote; the chord the judge draws across such a gap
    cuts corners, so it can miss patches and cut into the object."""
    intervals = np.diff(np.asarray(stamps_s, float))
    intervals = intervals[intervals > 0]
    if len(intervals) == 0:
        return RecordGaps(0, 0.0, 0.0)
    median = float(np.median(intervals))
    long = intervals[intervals > gap_factor * median]
    return RecordGaps(int(len(long)), float(intervals.max()), median)
