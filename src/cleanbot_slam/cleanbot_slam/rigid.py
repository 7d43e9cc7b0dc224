"""Rigid transforms between 3D point sets (thesis Sec. 3.1.1.2-3): the closed-form least-squares solution
(Horn / Umeyama, no scale) and RANSAC over 4-point samples with a depth-dependent Mahalanobis inlier test."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# Kinect depth noise grows with the square of the depth (Khoshelham and Elberink 2012: 1.425e-3 z^2).
DEPTH_NOISE_PER_M2 = 1.425e-3
CHI2_3DOF_99 = 11.345
RANSAC_BATCH = 50           # hypotheses scored per batch
RANSAC_CONFIDENCE = 0.99    # wanted probability of having drawn one all-inlier sample


def align_rigid(model: np.ndarray, data: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and translation t minimising sum |R model_k + t - data_k|^2 (Horn / Umeyama, no scale)."""
    model, data = np.asarray(model, float), np.asarray(data, float)
    mu_m, mu_d = model.mean(axis=0), data.mean(axis=0)
    u, _, vt = np.linalg.svd((data - mu_d).T @ (model - mu_m))
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1.0   # a reflection is no rigid motion
    rotation = u @ s @ vt
    return rotation, mu_d - rotation @ mu_m


def _batch_align(model: np.ndarray, data: np.ndarray):
    """align_rigid for a batch of samples: model, data (B, K, 3) -> R (B, 3, 3), t (B, 3)."""
    mu_m, mu_d = model.mean(axis=1, keepdims=True), data.mean(axis=1, keepdims=True)
    h = np.matmul((data - mu_d).transpose(0, 2, 1), model - mu_m)
    u, _, vt = np.linalg.svd(h)
    s = np.broadcast_to(np.eye(3, dtype=model.dtype), h.shape).copy()
    s[:, 2, 2] = np.sign(np.linalg.det(u) * np.linalg.det(vt))   # a reflection is no rigid motion
    rotation = u @ s @ vt
    return rotation, mu_d[:, 0] - np.matmul(rotation, mu_m[:, 0, :, None])[:, :, 0]


def point_covariances(points: np.ndarray, focal_px: float, pixel_sigma: float = 1.0) -> np.ndarray:
    """Per-point 3x3 covariance in the camera frame: depth noise along z, pixel noise across (z / f)."""
    z = points[:, 2]
    sigma_z = np.maximum(DEPTH_NOISE_PER_M2 * z**2, 1e-3)
    sigma_xy = np.maximum(pixel_sigma * z / focal_px, 1e-4)
    covariance = np.zeros((len(points), 3, 3))
    covariance[:, 0, 0] = covariance[:, 1, 1] = sigma_xy**2
    covariance[:, 2, 2] = sigma_z**2
    return covariance


@dataclass(frozen=True)
class RigidEstimate:
    transform: np.ndarray       # 4x4: maps source points onto target points
    inliers: np.ndarray         # indices into the correspondences
    information: np.ndarray     # 6x6, (x, y, z, roll, pitch, yaw) order, from the inliers' alignment


def mahalanobis_squared(rotation, translation, source, target, cov_source, cov_target) -> np.ndarray:
    residual = target - (source @ rotation.T + translation)
    covariance = rotation @ cov_source @ rotation.T + cov_target
    return np.einsum("ni,nij,nj->n", residual, np.linalg.inv(covariance), residual)


def _point_jacobians(moved: np.ndarray) -> np.ndarray:
    """d(moved point) / d(xi) for a perturbation on the left, T <- Exp(xi) T, xi = (x, y, z, roll, pitch, yaw):
    J = [I, -[p]x] with p the point after the full transform (rotation and translation)."""
    jacobian = np.zeros((len(moved), 3, 6))
    jacobian[:, :, :3] = np.eye(3)
    x, y, z = moved[:, 0], moved[:, 1], moved[:, 2]
    jacobian[:, 0, 4], jacobian[:, 0, 5] = z, -y
    jacobian[:, 1, 3], jacobian[:, 1, 5] = -z, x
    jacobian[:, 2, 3], jacobian[:, 2, 4] = y, -x
    return jacobian


def alignment_information(rotation, source, cov_source, cov_target, translation) -> np.ndarray:
    """Information of the transform from the aligned inliers: sum J^T C^-1 J with J = [I, -[R p + t]x] (the
    translation belongs in the lever arm of a left perturbation; leaving it out skews the rotation-translation
    coupling of long edges)."""
    moved = source @ rotation.T + translation
    covariance = rotation @ cov_source @ rotation.T + cov_target
    jacobian = _point_jacobians(moved)
    return np.matmul(np.matmul(jacobian.transpose(0, 2, 1), np.linalg.inv(covariance)), jacobian).sum(axis=0)


def refine_mahalanobis(rotation, translation, source, target, cov_source, cov_target, iterations: int = 2):
    """Gauss-Newton on sum r^T C^-1 r (r = target - (R source + t), C = R C_source R^T + C_target): the
    closed form weighs every coordinate alike, but Kinect depth is several times noisier than the keypoint's
    image position at 2 m (Sec. 3.1.1.3), so the weighted optimum moves less along the noisy axes."""
    # The weights change with the rotation only by the update's few milliradians: computed once.
    weight = np.linalg.inv(rotation @ cov_source @ rotation.T + cov_target)
    for _ in range(iterations):
        moved = source @ rotation.T + translation
        jacobian = _point_jacobians(moved)
        weighted_jacobian = np.matmul(jacobian.transpose(0, 2, 1), weight)   # J^T W, (N, 6, 3)
        hessian = np.matmul(weighted_jacobian, jacobian).sum(axis=0)
        gradient = np.matmul(weighted_jacobian, (target - moved)[:, :, None]).sum(axis=0)[:, 0]
        step = np.linalg.solve(hessian, gradient)
        update, _ = cv2.Rodrigues(step[3:])
        rotation, translation = update @ rotation, update @ translation + step[:3]
    return rotation, translation


def _score_hypotheses(source32, target32, limit, rng, count: int) -> np.ndarray:
    """(count, N) inlier masks of `count` hypotheses, each the closed form on 4 distinct random pairs.
    In float32 (millimetres against metres of range: far inside its precision), as one batched matrix product."""
    # 4 distinct points per hypothesis: the 4 smallest of n random keys (a partial sort, O(n) per row).
    samples = np.argpartition(rng.random((count, len(source32)), dtype=np.float32), 3, axis=1)[:, :4]
    rotations, translations = _batch_align(source32[samples], target32[samples])
    # (B, 3, N) layout: the squared distance is then a sum of three contiguous rows, not a reduction over axes of 3.
    residuals = np.matmul(rotations, np.ascontiguousarray(source32.T))
    residuals += translations[:, :, None]
    residuals -= target32.T
    np.square(residuals, out=residuals)
    return residuals[:, 0] + residuals[:, 1] + residuals[:, 2] < limit


def estimate_rigid_transform(source: np.ndarray, target: np.ndarray, cov_source: np.ndarray, cov_target: np.ndarray,
                             rng: np.random.Generator, iterations: int = 200, min_inliers: int = 15,
                             threshold_chi2: float = CHI2_3DOF_99) -> RigidEstimate | None:
    """RANSAC on 4-point samples (up to `iterations`, solved in batches), re-estimated on the best inlier set
    (twice: the refit can gather more inliers) by the closed form refined to the Mahalanobis optimum.
    None when no hypothesis reaches min_inliers."""
    n = len(source)
    if n < max(4, min_inliers):
        return None
    # Scoring hypotheses: the rotation-invariant part of each pair's covariance (its mean variance), so one
    # batched computation serves every hypothesis; the refits below use the full anisotropic test.
    variance = (np.trace(cov_source, axis1=1, axis2=2) + np.trace(cov_target, axis1=1, axis2=2)) / 3.0
    limit = (threshold_chi2 * variance).astype(np.float32)
    source32, target32 = source.astype(np.float32), target.astype(np.float32)
    # Hypotheses in batches, stopping once the best inlier fraction w makes a clean 4-point sample all but
    # certain to have been drawn (1 - (1 - w^4)^drawn >= 99%): pairs of consecutive frames, with most matches
    # inliers, need a few dozen hypotheses instead of all of them.
    best_inside, best_count, drawn = None, -1, 0
    while drawn < iterations:
        batch = min(RANSAC_BATCH, iterations - drawn)
        inside = _score_hypotheses(source32, target32, limit, rng, batch)
        counts = np.count_nonzero(inside, axis=1)
        winner = int(np.argmax(counts))
        if counts[winner] > best_count:
            best_inside, best_count = inside[winner], int(counts[winner])
        drawn += batch
        clean_sample = (best_count / n) ** 4
        if clean_sample >= 1.0 or (clean_sample > 0.0 and
                                   drawn >= np.log(1.0 - RANSAC_CONFIDENCE) / np.log1p(-clean_sample)):
            break
    if best_count < min_inliers:
        return None
    best = np.flatnonzero(best_inside)

    def fit(inliers):
        rotation, translation = align_rigid(source[inliers], target[inliers])
        return refine_mahalanobis(rotation, translation, source[inliers], target[inliers], cov_source[inliers],
                                  cov_target[inliers])

    fitted_to = None
    for _ in range(2):
        rotation, translation = fit(best)
        fitted_to = best
        refit = np.flatnonzero(mahalanobis_squared(rotation, translation, source, target, cov_source, cov_target)
                               < threshold_chi2)
        if len(refit) < min_inliers or np.array_equal(refit, best):
            break
        best = refit
    if fitted_to is not best:   # the inlier set grew since the last fit
        rotation, translation = fit(best)
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rotation, translation
    information = alignment_information(rotation, source[best], cov_source[best], cov_target[best], translation)
    return RigidEstimate(transform, best, information)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def information_in_local_frame(transform: np.ndarray, information_left: np.ndarray) -> np.ndarray:
    """Move a 6x6 information from a perturbation on the left (target frame), as alignment_information gives it,
    to one on the right (the transform's own frame), as pose-graph edges use: I_R = Ad^T I_L Ad.
    Both in (x, y, z, roll, pitch, yaw) order."""
    ad = adjoint(transform)   # delta_left = Ad delta_right
    return ad.T @ information_left @ ad


def adjoint(transform: np.ndarray) -> np.ndarray:
    """Adjoint of a rigid transform in (translation, rotation) order: T Exp(xi) = Exp(Ad_T xi) T."""
    rotation, translation = transform[:3, :3], transform[:3, 3]
    result = np.zeros((6, 6))
    result[:3, :3] = rotation
    result[:3, 3:] = _skew(translation) @ rotation
    result[3:, 3:] = rotation
    return result


def squared_mahalanobis(expected: np.ndarray, measured: np.ndarray, information: np.ndarray) -> float:
    """How far a measured relative pose is from an expected one under the expected's 6x6 information, with the
    error expected^-1 measured as (translation, rotation vector) in the (x, y, z, roll, pitch, yaw) edge order."""
    from scipy.spatial.transform import Rotation
    error = np.linalg.inv(expected) @ measured
    vector = np.concatenate([error[:3, 3], Rotation.from_matrix(error[:3, :3]).as_rotvec()])
    return float(vector @ information @ vector)
