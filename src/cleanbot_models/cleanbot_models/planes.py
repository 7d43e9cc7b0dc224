"""Planes in point clouds: one RANSAC fit for the coverage package's surface patches (Sec. 4.1.1) and the table of
ch. 5 (Sec. 5.1.2)."""
from __future__ import annotations

import numpy as np


def fit_plane_ransac(points: np.ndarray, inlier_distance_m: float, iterations: int,
                     rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """RANSAC plane fit [Fischler and Bolles; thesis Sec. 4.1.1 step 2], refined by least squares on the inliers.

    Returns (centroid, unit normal, inlier mask) or None when every 3-point sample is degenerate. All hypotheses
    are scored at once (iterations x points distances), which is what keeps one fit in the tens of microseconds.
    """
    count = len(points)
    # Samples that repeat a point are degenerate and dropped below with the collinear ones.
    samples = rng.integers(0, count, size=(iterations, 3)) if count > 3 else np.arange(3)[None, :]
    a, b, c = points[samples[:, 0]], points[samples[:, 1]], points[samples[:, 2]]
    normals = np.cross(b - a, c - a)
    lengths = np.linalg.norm(normals, axis=1)
    usable = lengths > 1e-12
    if not usable.any():
        return None
    normals = normals[usable] / lengths[usable, None]
    distances = np.abs((points[None, :, :] - a[usable, None, :]) @ normals[:, :, None])[..., 0]
    inliers = distances < inlier_distance_m
    best = inliers[np.argmax(inliers.sum(axis=1))]
    centroid, normal = _least_squares_plane(points[best])
    # Re-select against the refined plane and fit once more; the members are then the points within the band of
    # the plane that is reported, so a patch never claims a point its plane does not represent.
    refined = np.abs((points - centroid) @ normal) < inlier_distance_m
    if refined.sum() >= 3:
        centroid, normal = _least_squares_plane(points[refined])
        best = np.abs((points - centroid) @ normal) < inlier_distance_m
    return centroid, normal, best


def _least_squares_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centroid = points.mean(axis=0)
    # The normal is the direction of least spread: the last right-singular vector of the centred points.
    return centroid, np.linalg.svd(points - centroid, full_matrices=False)[2][-1]
