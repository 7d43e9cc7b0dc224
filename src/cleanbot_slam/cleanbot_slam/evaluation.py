"""Trajectory accuracy exactly as the TUM RGB-D benchmark's tools define it (Sturm et al., IROS 2012; Sec. 3.2.1).

ATE: associate estimate and ground-truth stamps (pairs within max_difference, closest first, each stamp used
once), align the estimated positions rigidly to the ground truth (Horn's closed form; no scale), and take the
RMSE of the remaining translational differences. RPE: the error of the relative motion over a fixed interval
(1 s by default), translational and rotational RMSE over all pairs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cleanbot_slam.rigid import align_rigid
from cleanbot_tools.tum import associate


@dataclass(frozen=True)
class AteResult:
    rmse_m: float
    mean_m: float
    median_m: float
    max_m: float
    pairs: int
    errors_m: np.ndarray
    stamps: np.ndarray
    aligned_positions: np.ndarray     # the estimate after alignment, at the associated stamps
    ground_truth_positions: np.ndarray
    alignment: np.ndarray             # (4, 4) rigid motion taking estimate positions into the ground truth's frame

    def aligned(self, positions) -> np.ndarray:
        """Any positions of the estimate (N, 3), e.g. all of them and not only the associated ones, after the
        alignment this ATE was measured with."""
        return np.asarray(positions, float) @ self.alignment[:3, :3].T + self.alignment[:3, 3]


def absolute_trajectory_error(gt_stamps, gt_poses, est_stamps, est_poses, max_difference: float = 0.02) -> AteResult:
    pairs = associate(gt_stamps, est_stamps, max_difference)
    if len(pairs) < 3:
        raise ValueError(f"only {len(pairs)} stamps of the estimate match the ground truth within {max_difference} s")
    gt = np.asarray(gt_poses)[pairs[:, 0], :3, 3]
    est = np.asarray(est_poses)[pairs[:, 1], :3, 3]
    rotation, translation = align_rigid(est, gt)
    alignment = np.eye(4)
    alignment[:3, :3], alignment[:3, 3] = rotation, translation
    aligned = est @ rotation.T + translation
    errors = np.linalg.norm(aligned - gt, axis=1)
    return AteResult(float(np.sqrt(np.mean(errors**2))), float(errors.mean()), float(np.median(errors)),
                     float(errors.max()), len(pairs), errors, np.asarray(gt_stamps)[pairs[:, 0]], aligned, gt,
                     alignment)


@dataclass(frozen=True)
class RpeResult:
    translation_rmse_m: float
    rotation_rmse_deg: float
    pairs: int
    interval_s: float


def relative_pose_error(gt_stamps, gt_poses, est_stamps, est_poses, interval_s: float = 1.0,
                        max_difference: float = 0.02) -> RpeResult:
    """Error of the motion over interval_s: for each associated pose i, the pose j closest to t_i + interval."""
    pairs = associate(gt_stamps, est_stamps, max_difference)
    if len(pairs) < 2:
        raise ValueError("fewer than two stamps of the estimate match the ground truth")
    stamps = np.asarray(est_stamps)[pairs[:, 1]]
    gt = np.asarray(gt_poses)[pairs[:, 0]]
    est = np.asarray(est_poses)[pairs[:, 1]]
    # A pair counts when its partner lies within half a sample spacing of the interval (or max_difference).
    tolerance = max(max_difference, 0.5 * float(np.median(np.diff(stamps)))) if len(stamps) > 1 else max_difference
    translation, rotation = [], []
    for i in range(len(stamps)):
        j = int(np.argmin(np.abs(stamps - (stamps[i] + interval_s))))
        if j <= i or abs(stamps[j] - stamps[i] - interval_s) > tolerance:
            continue
        error = np.linalg.inv(np.linalg.inv(gt[i]) @ gt[j]) @ (np.linalg.inv(est[i]) @ est[j])
        translation.append(np.linalg.norm(error[:3, 3]))
        rotation.append(np.degrees(np.arccos(np.clip((np.trace(error[:3, :3]) - 1) / 2, -1.0, 1.0))))
    if not translation:
        raise ValueError(f"the trajectory spans less than the RPE interval of {interval_s} s")
    return RpeResult(float(np.sqrt(np.mean(np.square(translation)))), float(np.sqrt(np.mean(np.square(rotation)))),
                     len(translation), interval_s)
