"""Pose graph and its optimisation with gtsam (thesis Sec. 3.1.2).

Vertices are camera poses (4x4 homogeneous matrices in the map frame); edges are relative poses with a
6x6 information matrix in the (x, y, z, roll, pitch, yaw) order of geometry_msgs covariances. gtsam's Pose3
tangent space is ordered (rotation, translation), so information matrices are permuted on the way in.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import gtsam
import numpy as np

KIND_VISUAL, KIND_ODOMETRY, KIND_IDENTITY = 0, 1, 2
ROBUST_KERNELS = ("none", "huber", "dcs")

# Index map from gtsam's (rx, ry, rz, tx, ty, tz) to the message order (x, y, z, roll, pitch, yaw).
_TO_GTSAM = np.array([3, 4, 5, 0, 1, 2])


def information_to_gtsam(information_xyz_rpy: np.ndarray) -> np.ndarray:
    information = np.asarray(information_xyz_rpy, dtype=float).reshape(6, 6)
    return information[np.ix_(_TO_GTSAM, _TO_GTSAM)]


@dataclass
class Edge:
    from_id: int
    to_id: int
    relative: np.ndarray          # 4x4: pose of `to` expressed in `from`
    information: np.ndarray       # 6x6, (x, y, z, roll, pitch, yaw) order
    kind: int = KIND_VISUAL
    inlier_count: int = 0


@dataclass
class OptimisationResult:
    poses: dict[int, np.ndarray]
    iterations: int
    initial_error: float
    final_error: float
    seconds: float


@dataclass
class PoseGraph:
    stamps: dict[int, float] = field(default_factory=dict)
    initial: dict[int, np.ndarray] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)

    def add_vertex(self, vertex_id: int, stamp_s: float, pose: np.ndarray) -> None:
        self.initial[vertex_id] = checked_pose(vertex_id, pose)
        self.stamps[vertex_id] = float(stamp_s)

    def add_edge(self, edge: Edge) -> None:
        check_edge(edge, self.initial)
        self.edges.append(edge)

    def optimise(self, robust_kernel: str = "none", kernel_parameter: float = 1.0,
                 max_iterations: int = 100) -> OptimisationResult:
        """Levenberg-Marquardt over all edges; the first vertex is held fixed (the gauge)."""
        check_kernel(robust_kernel)
        if not self.initial:
            raise ValueError("the pose graph is empty")
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        for vertex, pose in self.initial.items():
            values.insert(vertex, gtsam.Pose3(pose))
        first = min(self.initial)
        graph.add(gtsam.PriorFactorPose3(first, gtsam.Pose3(self.initial[first]),
                                         gtsam.noiseModel.Constrained.All(6)))
        for edge in self.edges:
            graph.add(between_factor(edge, robust_kernel, kernel_parameter))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(max_iterations)
        start = time.perf_counter()
        optimiser = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
        initial_error = graph.error(values)
        result = optimiser.optimize()
        seconds = time.perf_counter() - start
        poses = {vertex: result.atPose3(vertex).matrix() for vertex in self.initial}
        return OptimisationResult(poses, optimiser.iterations(), initial_error, graph.error(result), seconds)


def checked_pose(vertex: int, pose) -> np.ndarray:
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise ValueError(f"vertex {vertex}: pose must be a finite 4x4 matrix")
    return pose


def check_edge(edge: Edge, vertices) -> None:
    for vertex in (edge.from_id, edge.to_id):
        if vertex not in vertices:
            raise ValueError(f"edge {edge.from_id}->{edge.to_id}: vertex {vertex} is not in the graph")
    information = np.asarray(edge.information, dtype=float).reshape(6, 6)
    if not np.isfinite(information).all() or np.linalg.eigvalsh(0.5 * (information + information.T)).min() <= 0:
        raise ValueError(f"edge {edge.from_id}->{edge.to_id}: information matrix must be finite and positive definite")


def check_kernel(robust_kernel: str) -> None:
    if robust_kernel not in ROBUST_KERNELS:
        raise ValueError(f"robust kernel must be one of {ROBUST_KERNELS}, got '{robust_kernel}'")


def between_factor(edge: Edge, robust_kernel: str, kernel_parameter: float) -> gtsam.BetweenFactorPose3:
    """One edge as a gtsam factor, its Gaussian noise wrapped in the robust kernel (Sec. 3.1.2)."""
    noise = gtsam.noiseModel.Gaussian.Information(information_to_gtsam(edge.information))
    if robust_kernel == "huber":
        noise = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(kernel_parameter), noise)
    elif robust_kernel == "dcs":
        noise = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.DCS.Create(kernel_parameter), noise)
    return gtsam.BetweenFactorPose3(edge.from_id, edge.to_id, gtsam.Pose3(edge.relative), noise)


class IncrementalPoseGraph:
    """Online mode of the backend: iSAM2 takes each frame's new vertex and edges and updates the estimate
    incrementally, so the cost per frame stays bounded instead of growing with the whole graph (Sec. 3.1.2
    evaluates offline; a robot needs the map while it drives)."""

    # iSAM2's Cholesky factorisation cannot take gtsam's hard constraints, so the gauge is a very tight prior.
    GAUGE_SIGMA = 1e-6

    def __init__(self, robust_kernel: str = "none", kernel_parameter: float = 1.0, relinearize_threshold: float = 0.01,
                 extra_iterations: int = 1):
        check_kernel(robust_kernel)
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(relinearize_threshold)
        params.relinearizeSkip = 1   # check every update (default 10): a loop closure relinearises at once
        self._isam = gtsam.ISAM2(params)
        self._kernel, self._parameter = robust_kernel, kernel_parameter
        # iSAM2 takes one Gauss-Newton step per update; after a loop closure one more brings it to the batch
        # optimum (1 mm -> 5e-7 m on the square-loop test).
        self._extra_iterations = extra_iterations
        self.stamps: dict[int, float] = {}
        self.edge_count = 0
        self._estimate: gtsam.Values | None = None

    def update(self, vertices: dict[int, tuple[float, np.ndarray]], edges: list[Edge]) -> float:
        """Add vertices {id: (stamp, initial pose)} and edges between known or new vertices; returns seconds."""
        start = time.perf_counter()
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        for vertex, (_, pose) in vertices.items():
            if vertex in self.stamps:
                raise ValueError(f"vertex {vertex} is already in the graph")
            pose = checked_pose(vertex, pose)
            values.insert(vertex, gtsam.Pose3(pose))
            if not self.stamps and vertex == min(vertices):
                graph.add(gtsam.PriorFactorPose3(vertex, gtsam.Pose3(pose),
                                                 gtsam.noiseModel.Isotropic.Sigma(6, self.GAUGE_SIGMA)))
        known = set(self.stamps) | set(vertices)
        for edge in edges:
            check_edge(edge, known)
        for edge in edges:
            graph.add(between_factor(edge, self._kernel, self._parameter))
        self._isam.update(graph, values)
        for _ in range(self._extra_iterations):
            self._isam.update()
        for vertex, (stamp, _) in vertices.items():
            self.stamps[vertex] = float(stamp)
        self.edge_count += len(edges)
        self._estimate = None
        return time.perf_counter() - start

    def poses(self) -> dict[int, np.ndarray]:
        if not self.stamps:
            return {}
        if self._estimate is None:
            self._estimate = self._isam.calculateEstimate()
        return {vertex: self._estimate.atPose3(vertex).matrix() for vertex in self.stamps}
