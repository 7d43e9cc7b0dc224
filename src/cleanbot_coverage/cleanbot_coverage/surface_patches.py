"""The object surface as a minimal set of locally planar patches (thesis Sec. 4.1.1, Algorithm 3 of Sec. 2.5).

For every point of the cloud: take its epsilon-neighbourhood, fit a plane by RANSAC, and accept the plane as a
candidate patch when the RMSE of its points to the plane is below a threshold. A patch's points are the
neighbourhood's points that agree with the plane (the RANSAC inliers), so a neighbourhood that straddles an edge
of the object gives the patch of the face its centre lies on, not a plane through the edge. The greedy set cover
(Algorithm 3) then picks the patch with the most still uncovered points until every point that some candidate
holds is covered, breaking ties at random (Sec. 4.1.1, step 1).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from cleanbot_coverage.interruption import check_interrupted
from cleanbot_models.planes import fit_plane_ransac


@dataclass(frozen=True)
class PatchParameters:
    """epsilon_m: neighbourhood radius. The thesis ties it to the tool's size without a value; 0.03 m is half the
    short side of the simulator's 0.09 x 0.06 m sponge face, so a patch fits under the sponge.
    inlier_distance_m / max_rmse_m: RANSAC inlier band and the acceptance threshold on the RMSE of the patch's
    points to its least-squares plane. The thesis sets the threshold by the sensor's noise without a value; a
    Kinect's depth noise near 1 m is a few millimetres.
    min_points: a neighbourhood with fewer points fits no plane worth keeping.
    ransac_iterations: plane hypotheses (3-point samples) per neighbourhood."""
    epsilon_m: float = 0.03
    inlier_distance_m: float = 0.005
    max_rmse_m: float = 0.003
    min_points: int = 5
    ransac_iterations: int = 32

    def __post_init__(self):
        for name in ("epsilon_m", "inlier_distance_m", "max_rmse_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")
        if self.min_points < 3 or self.ransac_iterations < 1:
            raise ValueError("min_points must be at least 3 and ransac_iterations at least 1")


@dataclass(frozen=True)
class SurfacePatches:
    """The selected patches (Sec. 4.1.1): patch i has centre centres[i] (on its plane), unit normal normals[i]
    pointing towards the viewpoint, and the cloud points members[i] (indices into points).

    points: the cloud the patches were made from, NaN rows already dropped (dropped_nan_points says how many).
    uncovered: indices of points that no acceptable patch holds (too curved or noisy there); empty on planar
    objects. seed_points[i]: the point whose neighbourhood made patch i. rmse_m[i]: RMSE of its members."""
    points: np.ndarray
    centres: np.ndarray
    normals: np.ndarray
    members: tuple[np.ndarray, ...]
    seed_points: np.ndarray
    rmse_m: np.ndarray
    uncovered: np.ndarray
    candidate_count: int
    dropped_nan_points: int
    viewpoint: np.ndarray

    def __len__(self) -> int:
        return len(self.centres)


@dataclass(frozen=True)
class _Candidates:
    seeds: np.ndarray
    centres: np.ndarray
    normals: np.ndarray
    members: list[np.ndarray]
    rmse_m: np.ndarray


def read_point_cloud(path: str | Path) -> np.ndarray:
    """The points (N x 3, float64) of a point cloud file: a NumPy .npy array (as cleanbot_sim's scan_object writes
    it, exactly as sampled) or a file Open3D reads (PLY, PCD, XYZ...)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"point cloud file '{path}' does not exist")
    if path.suffix.lower() == ".npy":
        try:
            points = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ValueError(f"point cloud file '{path}' is not a NumPy array file: {exc}") from None
        if points.ndim != 2 or points.shape[1] != 3 or not np.issubdtype(points.dtype, np.number):
            raise ValueError(f"point cloud file '{path}' holds a {points.dtype} array of shape {points.shape}, "
                             "expected N x 3 numbers")
        if len(points) == 0:
            raise ValueError(f"point cloud file '{path}' holds no points")
        return points.astype(float)
    import open3d as o3d
    cloud = o3d.io.read_point_cloud(str(path))
    points = np.asarray(cloud.points, dtype=float)
    if len(points) == 0:
        raise ValueError(f"point cloud file '{path}' holds no points (or is not a point cloud Open3D can read)")
    return points


def clean_points(points) -> tuple[np.ndarray, int]:
    """(finite points, number of rows dropped for NaN or infinite coordinates); ValueError when too few remain."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"a point cloud is an N x 3 array, got shape {points.shape}")
    if len(points) == 0:
        raise ValueError("the point cloud is empty")
    finite = np.isfinite(points).all(axis=1)
    dropped = int((~finite).sum())
    points = points[finite]
    if len(points) == 0:
        raise ValueError(f"every one of the {dropped} points has NaN or infinite coordinates")
    if len(points) == 1:
        after = f" (after dropping {dropped} NaN points)" if dropped else ""
        raise ValueError(f"the point cloud has a single point{after}: a surface needs at least 3")
    return points, dropped


def candidate_patches(points: np.ndarray, parameters: PatchParameters, rng: np.random.Generator,
                      viewpoint: np.ndarray) -> _Candidates:
    """Sec. 4.1.1 steps 1-3 for every point: epsilon-neighbourhood (KD-tree), RANSAC plane, RMSE acceptance."""
    tree = cKDTree(points)
    seeds, centres, normals, members, rmses = [], [], [], [], []
    for seed, neighbourhood in enumerate(_neighbourhoods(tree, points, parameters.epsilon_m)):
        if seed % 256 == 0:
            check_interrupted()
        if len(neighbourhood) < parameters.min_points:
            continue
        neighbourhood = np.asarray(neighbourhood)
        local = points[neighbourhood]
        fit = fit_plane_ransac(local, parameters.inlier_distance_m, parameters.ransac_iterations, rng)
        if fit is None:
            continue
        centroid, normal, inliers = fit
        seed_position = int(np.flatnonzero(neighbourhood == seed)[0])
        # The patch must hold the point it was built for: then every point with an acceptable neighbourhood
        # can be covered, including points on the object's edges.
        if inliers.sum() < parameters.min_points or not inliers[seed_position]:
            continue
        residuals = (local[inliers] - centroid) @ normal
        rmse = float(np.sqrt(np.mean(residuals ** 2)))
        if rmse > parameters.max_rmse_m:
            continue
        if normal @ (viewpoint - centroid) < 0:
            normal = -normal
        seeds.append(seed)
        centres.append(centroid)
        normals.append(normal)
        members.append(np.sort(neighbourhood[inliers]))
        rmses.append(rmse)
    return _Candidates(np.asarray(seeds, int), np.asarray(centres).reshape(-1, 3), np.asarray(normals).reshape(-1, 3),
                       members, np.asarray(rmses))


def _neighbourhoods(tree: cKDTree, points: np.ndarray, radius_m: float, chunk: int = 2048):
    """The radius neighbourhood of every point, in order, queried a chunk at a time: a dense cloud's neighbourhoods
    all at once would hold the memory and the thread for seconds, with no check of an interruption between (the
    caller checks every few points)."""
    for start in range(0, len(points), chunk):
        yield from tree.query_ball_point(points[start:start + chunk], radius_m)


def greedy_set_cover(members: list[np.ndarray], universe_size: int, rng: np.random.Generator) -> list[int]:
    """Algorithm 3 (Sec. 2.5): repeatedly take the set with the most uncovered elements, ties broken at random,
    until every element that some set holds is covered. Returns the chosen set indices in the order chosen."""
    if not members:
        return []
    lengths = np.array([len(m) for m in members])
    incidence = sparse.csr_matrix((np.ones(lengths.sum()), (np.repeat(np.arange(len(members)), lengths),
                                                            np.concatenate(members))),
                                  shape=(len(members), universe_size))
    by_element = incidence.T.tocsr()
    uncovered_counts = lengths.astype(np.int64)
    covered = np.zeros(universe_size, bool)
    chosen = []
    while uncovered_counts.max() > 0:
        if len(chosen) % 64 == 0:
            check_interrupted()
        best = uncovered_counts.max()
        chosen_set = int(rng.choice(np.flatnonzero(uncovered_counts == best)))
        chosen.append(chosen_set)
        newly = members[chosen_set][~covered[members[chosen_set]]]
        covered[newly] = True
        # Every set that holds a newly covered element has that many fewer uncovered elements.
        uncovered_counts -= np.asarray(by_element[newly].sum(axis=0)).ravel().astype(np.int64)
    return chosen


def surface_patches(points, viewpoint, parameters: PatchParameters = PatchParameters(),
                    rng: np.random.Generator | None = None) -> SurfacePatches:
    """Sec. 4.1.1: the planar patches that cover the cloud, normals towards viewpoint (the robot's sensor).

    ValueError when the cloud is empty, a single point, all NaN, or yields no acceptable patch."""
    rng = np.random.default_rng(0) if rng is None else rng
    points, dropped = clean_points(points)
    viewpoint = np.asarray(viewpoint, float).reshape(3)
    if not np.isfinite(viewpoint).all():
        raise ValueError(f"the viewpoint must be finite, got {viewpoint}")
    candidates = candidate_patches(points, parameters, rng, viewpoint)
    nan_note = f" ({dropped} NaN points dropped)" if dropped else ""
    if len(candidates.seeds) == 0:
        raise ValueError(f"no valid patch in a cloud of {len(points)} points{nan_note}: no epsilon-neighbourhood "
                         f"(epsilon {parameters.epsilon_m} m) holds {parameters.min_points} points on a plane within "
                         f"RMSE {parameters.max_rmse_m} m")
    chosen = greedy_set_cover(candidates.members, len(points), rng)
    covered = np.zeros(len(points), bool)
    for index in chosen:
        covered[candidates.members[index]] = True
    return SurfacePatches(points=points, centres=candidates.centres[chosen], normals=candidates.normals[chosen],
                          members=tuple(candidates.members[i] for i in chosen), seed_points=candidates.seeds[chosen],
                          rmse_m=candidates.rmse_m[chosen], uncovered=np.flatnonzero(~covered),
                          candidate_count=len(candidates.seeds), dropped_nan_points=dropped, viewpoint=viewpoint)
