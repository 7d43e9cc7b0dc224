"""Which surface patches the sponge actually touched while the arm moved (the check of an executed coverage plan).

A patch counts as touched when, at some instant of the motion, its centre lies on the sponge's contact face:
inside the face rectangle (Sponge.face_size, centred on the face frame's origin, x along face_size[0]) and within
plane_tolerance_m of the face plane. Where the patch normal is known, the face must also lie flat on the patch
(its z, which points into the wiped surface, within max_tilt_rad of the inward normal), so that an edge of a
tilted sponge sweeping past a centre does not count as wiping it.

The motion is what the simulator's controller does between the joint positions it is given or reports: straight
lines in joint space, the short way round for continuous joints (cleanbot_sim.pr2.Pr2.advance). densify_joint_path
fills those lines in finely enough that no touch falls between two checked configurations.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_models.planar import wrap_angles


@dataclass(frozen=True)
class TouchCriterion:
    """plane_tolerance_m: how far off the face plane a centre may be (the simulator's sponge rests on the surface
    to within its contact tolerance; a few mm). max_tilt_rad: largest angle between the face's z and the inward
    patch normal (ignored without normals)."""
    face_size_m: tuple[float, float] = (0.09, 0.06)
    plane_tolerance_m: float = 0.005
    max_tilt_rad: float = math.radians(15.0)

    def __post_init__(self):
        if min(self.face_size_m) <= 0 or self.plane_tolerance_m <= 0 or not 0 < self.max_tilt_rad <= math.pi:
            raise ValueError("face sizes and plane_tolerance_m must be positive and max_tilt_rad in (0, pi]")


@dataclass(frozen=True)
class TouchReport:
    """touched[i]: patch i (of the patches checked) was under the sponge face at some instant; first_touch_index[i]
    the index of that instant in the checked configurations (-1 where never)."""
    touched: np.ndarray
    first_touch_index: np.ndarray

    @property
    def touched_count(self) -> int:
        return int(self.touched.sum())

    @property
    def touched_fraction(self) -> float:
        return float(self.touched.mean()) if len(self.touched) else 0.0


def densify_joint_path(joint_positions: np.ndarray, continuous: np.ndarray, max_step_rad: float = 0.01) -> np.ndarray:
    """The configurations along the straight joint-space segments between consecutive rows, no joint moving more
    than max_step_rad between two returned rows; continuous joints go the short way round (and are not rewrapped)."""
    if not max_step_rad > 0:
        raise ValueError(f"max_step_rad must be positive, got {max_step_rad}")
    q = np.asarray(joint_positions, float)
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"expected an (N, J) array of joint positions with N >= 1, got shape {q.shape}")
    if len(q) == 1:
        return q.copy()
    deltas = np.diff(q, axis=0)
    continuous = np.asarray(continuous, bool)
    deltas[:, continuous] = wrap_angles(deltas[:, continuous])
    steps = np.maximum(1, np.ceil(np.abs(deltas).max(axis=1) / max_step_rad).astype(int))
    rows = [q[k] + np.outer(np.arange(steps[k]) / steps[k], deltas[k]) for k in range(len(deltas))]
    rows.append(q[-1:])
    return np.vstack(rows)


def sponge_face_poses(arm: Pr2RightArm, joint_positions: np.ndarray) -> np.ndarray:
    """World poses (M, 4, 4) of the sponge face at each configuration."""
    return arm.forward(np.asarray(joint_positions, float).reshape(-1, 7)).reshape(-1, 4, 4)


def touched_patches(face_poses: np.ndarray, patch_centres: np.ndarray, patch_normals: np.ndarray | None = None,
                    criterion: TouchCriterion = TouchCriterion(), chunk: int = 2048) -> TouchReport:
    """Which patch centres came onto the sponge face over the sequence of face poses (see the module docstring)."""
    poses = np.asarray(face_poses, float).reshape(-1, 4, 4)
    centres = np.asarray(patch_centres, float).reshape(-1, 3)
    first = np.full(len(centres), -1, int)
    if len(poses) == 0 or len(centres) == 0:
        return TouchReport(touched=first >= 0, first_touch_index=first)
    half = np.asarray(criterion.face_size_m, float) / 2
    min_alignment = math.cos(criterion.max_tilt_rad)
    inward = None if patch_normals is None else -_unit_rows(np.asarray(patch_normals, float).reshape(-1, 3))
    for start in range(0, len(poses), chunk):
        block = poses[start:start + chunk]
        rotations, origins = block[:, :3, :3], block[:, :3, 3]
        # Centres in each face frame: R^T (c - t), as (poses, patches, 3).
        local = np.einsum("mji,mpj->mpi", rotations, centres[None, :, :] - origins[:, None, :])
        on_face = ((np.abs(local[..., 0]) <= half[0]) & (np.abs(local[..., 1]) <= half[1])
                   & (np.abs(local[..., 2]) <= criterion.plane_tolerance_m))
        if inward is not None:
            on_face &= (rotations[:, :, 2] @ inward.T) >= min_alignment
        hit = on_face.any(axis=0) & (first < 0)
        first[hit] = start + on_face[:, hit].argmax(axis=0)
    return TouchReport(touched=first >= 0, first_touch_index=first)


def touched_by_motion(arm: Pr2RightArm, joint_positions: np.ndarray, patch_centres: np.ndarray,
                      patch_normals: np.ndarray | None = None, criterion: TouchCriterion | None = None,
                      max_step_rad: float = 0.01) -> TouchReport:
    """touched_patches over the arm's motion through these configurations (densified, forward kinematics)."""
    criterion = TouchCriterion(face_size_m=tuple(arm.sponge.face_size)) if criterion is None else criterion
    dense = densify_joint_path(joint_positions, arm.limits.continuous, max_step_rad)
    return touched_patches(sponge_face_poses(arm, dense), patch_centres, patch_normals, criterion)


def _unit_rows(vectors: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(vectors, axis=1, keepdims=True)
    if np.any(~np.isfinite(norms)) or np.any(norms < 1e-12):
        raise ValueError("every patch normal must be a finite, non-zero vector")
    return vectors / norms
