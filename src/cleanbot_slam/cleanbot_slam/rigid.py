"""Rigid transforms between 3D point sets (thesis Sec. 3.1.1.2-3): the closed-form least-squares solution
(Horn / Umeyama, no scale) and RANSAC over 4-point samples with a depth-dependent Mahalanobis inlier test."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Kinect depth noise grows with the square of the depth (Khoshelham and Elberink 2012: 1.425e-3 z^2).
DEPTH_NOISE_PER_M2 = 1.425e-3
CHI2_3DOF_99 = 11.345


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
    h = np.einsum("bki,bkj->bij", data - mu_d, model - mu_m)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(u) * np.linalg.det(vt))
    s = np.tile(np.eye(3), (len(model), 1, 1))
    s[:, 2, 2] = d
    rotation = u @ s @ vt
    return rotation, mu_d[:, 0] - np.einsum("bij,bj->bi", rotation, mu_m[:, 0])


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


def alignment_information(rotation, source, cov_source, cov_target) -> np.ndarray:
    """Information of the transform from the aligned inliers: sum J^T C^-1 J with J = [I, -[R p]x]."""
    moved = source @ rotation.T
    covariance = rotation @ cov_source @ rotation.T + cov_target
    inverse = np.linalg.inv(covariance)
    jacobian = np.zeros((len(source), 3, 6))
    jacobian[:, :, :3] = np.eye(3)
    x, y, z = moved[:, 0], moved[:, 1], moved[:, 2]
    jacobian[:, 0, 4], jacobian[:, 0, 5] = z, -y
    jacobian[:, 1, 3], jacobian[:, 1, 5] = -z, x
    jacobian[:, 2, 3], jacobian[:, 2, 4] = y, -x
    return np.einsum("nki,nkl,nlj->ij", jacobian, inverse, jacobian)


def estimate_rigid_transform(source: np.ndarray, target: np.ndarray, cov_source: np.ndarray, cov_target: np.ndarray,
                             rng: np.random.Generator, iterations: int = 200, min_inliers: int = 15,
                             threshold_chi2: float = CHI2_3DOF_99) -> RigidEstimate | None:
    """RANSAC on 4-point samples (all hypotheses solved in one batch), re-estimated on the best inlier set
    (twice: the refit can gather more inliers). None when no hypothesis reaches min_inliers."""
    n = len(source)
    if n < max(4, min_inliers):
        return None
    samples = np.argsort(rng.random((iterations, n)), axis=1)[:, :4]   # 4 distinct points per hypothesis
    rotations, translations = _batch_align(source[samples], target[samples])
    # Scoring all hypotheses: the rotation-invariant part of each pair's covariance (its mean variance), so one
    # batched computation serves every hypothesis; the refits below use the full anisotropic test.
    variance = (np.trace(cov_source, axis1=1, axis2=2) + np.trace(cov_target, axis1=1, axis2=2)) / 3.0
    moved = np.einsum("bij,nj->bni", rotations, source) + translations[:, None, :]
    scores = np.sum((target[None] - moved) ** 2, axis=2) / variance[None]
    counts = np.count_nonzero(scores < threshold_chi2, axis=1)
    winner = int(np.argmax(counts))
    if counts[winner] < min_inliers:
        return None
    best = np.flatnonzero(scores[winner] < threshold_chi2)
    for _ in range(2):
        rotation, translation = align_rigid(source[best], target[best])
        refit = np.flatnonzero(mahalanobis_squared(rotation, translation, source, target, cov_source, cov_target)
                               < threshold_chi2)
        if len(refit) < min_inliers:
            break
        best = refit
    rotation, translation = align_rigid(source[best], target[best])
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rotation, translation
    information = alignment_information(rotation, source[best], cov_source[best], cov_target[best])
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
