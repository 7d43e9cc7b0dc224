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
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise ValueError(f"vertex {vertex_id}: pose must be a finite 4x4 matrix")
        self.stamps[vertex_id] = float(stamp_s)
        self.initial[vertex_id] = pose

    def add_edge(self, edge: Edge) -> None:
        for vertex in (edge.from_id, edge.to_id):
            if vertex not in self.initial:
                raise ValueError(f"edge {edge.from_id}->{edge.to_id}: vertex {vertex} is not in the graph")
        information = np.asarray(edge.information, dtype=float).reshape(6, 6)
        if not np.isfinite(information).all() or np.linalg.eigvalsh(0.5 * (information + information.T)).min() <= 0:
            raise ValueError(f"edge {edge.from_id}->{edge.to_id}: information matrix must be finite and positive definite")
        self.edges.append(edge)

    def optimise(self, robust_kernel: str = "none", kernel_parameter: float = 1.0,
                 max_iterations: int = 100) -> OptimisationResult:
        """Levenberg-Marquardt over all edges; the first vertex is held fixed (the gauge)."""
        if robust_kernel not in ROBUST_KERNELS:
            raise ValueError(f"robust kernel must be one of {ROBUST_KERNELS}, got '{robust_kernel}'")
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
            noise = gtsam.noiseModel.Gaussian.Information(information_to_gtsam(edge.information))
            if robust_kernel == "huber":
                noise = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(kernel_parameter), noise)
            elif robust_kernel == "dcs":
                noise = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.DCS.Create(kernel_parameter), noise)
            graph.add(gtsam.BetweenFactorPose3(edge.from_id, edge.to_id, gtsam.Pose3(edge.relative), noise))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(max_iterations)
        start = time.perf_counter()
        optimiser = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
        initial_error = graph.error(values)
        result = optimiser.optimize()
        seconds = time.perf_counter() - start
        poses = {vertex: result.atPose3(vertex).matrix() for vertex in self.initial}
        return OptimisationResult(poses, optimiser.iterations(), initial_error, graph.error(result), seconds)
