"""The Euclidean graph over the surface patches (thesis Sec. 4.1.2).

Nodes are the patches the arm reaches from its current base pose (IK of the sponge pose on the patch, with the
arm's links clear of the scene and the sponge resting on the patch without entering another part). Each
node is joined to its k nearest reachable neighbours within radius r by a straight edge, and an edge is kept only
when the sponge, swept along it, touches neither the object nor the rest of the scene (sponge_sweep, against the
collision_scene of the scenario). The connected components are returned separately, since the planners solve each
on its own (Sec. 4.1.2, last paragraph).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import Pr2RightArm, reference_tangent, surface_tool_pose, wrapped_difference
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.interruption import check_interrupted
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.surface_patches import SurfacePatches


@dataclass(frozen=True)
class GraphParameters:
    """k / radius_m: the thesis's k = 8 nearest neighbours within r = 10 cm (Sec. 4.4).
    tool_clearance_m: how far the checked sponge box is lifted off the surface (see sponge_sweep).
    sweep_step_m / sweep_step_rad: the largest move and turn of the sponge between two collision checks.
    ik_restarts: random restarts of the reachability IK beyond the seed from the nearest reached patch.
    check_arm_links: a patch is reachable only by a solution whose arm links are clear of the scene
    (arm_collision); False: the sponge alone decides, as in the thesis."""
    k: int = 8
    radius_m: float = 0.10
    tool_clearance_m: float = 0.005
    sweep_step_m: float = 0.005
    sweep_step_rad: float = math.radians(5.0)
    ik_restarts: int = 8
    check_arm_links: bool = True

    def __post_init__(self):
        if self.k < 1 or not self.radius_m > 0 or self.sweep_step_m <= 0 or self.sweep_step_rad <= 0:
            raise ValueError("k must be at least 1, and radius_m and the sweep steps positive")
        if self.tool_clearance_m < 0 or self.ik_restarts < 0:
            raise ValueError("tool_clearance_m and ik_restarts must not be negative")


@dataclass(frozen=True)
class EuclideanGraph:
    """Sec. 4.1.2's graph over patches (indices into patches.centres).

    reachable[i]: IK found a solution for patch i. joint_solutions[i] (NaN rows where unreachable): that solution
    for the sponge on patch i travelling along reference_tangents[i]; any other travel direction over the patch
    differs only in the wrist roll (Pr2RightArm.rotate_about_tool_z, see solution_for).
    edges (E x 2, i < j) are the collision-free candidate edges, edge_lengths_m their lengths; rejected_edges the
    candidates whose sweep collided. components: patch indices of each connected component of the reachable
    patches, largest first (an isolated reachable patch is a component of one). timings_s: per stage."""
    patches: SurfacePatches
    reachable: np.ndarray
    joint_solutions: np.ndarray
    reference_tangents: np.ndarray
    edges: np.ndarray
    edge_lengths_m: np.ndarray
    rejected_edges: np.ndarray
    components: tuple[np.ndarray, ...]
    parameters: GraphParameters
    timings_s: dict = field(default_factory=dict)

    def adjacency(self) -> np.ndarray:
        """A of Eq. 4.4: adjacency[i, j] = True where patches i and j are joined by an edge."""
        size = len(self.reachable)
        matrix = np.zeros((size, size), bool)
        matrix[self.edges[:, 0], self.edges[:, 1]] = True
        matrix[self.edges[:, 1], self.edges[:, 0]] = True
        return matrix

    def tool_pose(self, patch: int, travel_direction: np.ndarray | None = None) -> np.ndarray:
        """The sponge pose on a patch travelling along travel_direction (default: the patch's reference tangent)."""
        direction = self.reference_tangents[patch] if travel_direction is None else travel_direction
        return surface_tool_pose(self.patches.centres[patch], self.patches.normals[patch], direction)

    def yaw_of(self, patch: int, travel_direction: np.ndarray) -> float:
        """The angle about the sponge's z from the patch's reference tangent to travel_direction."""
        pose = self.tool_pose(patch, travel_direction)
        reference, x, z = self.reference_tangents[patch], pose[:3, 0], pose[:3, 2]
        return math.atan2(np.cross(reference, x) @ z, reference @ x)

    def solution_for(self, arm: Pr2RightArm, patch: int, travel_direction: np.ndarray,
                     reference_solutions: np.ndarray | None = None) -> np.ndarray:
        """Joint solution(s) for the sponge on a patch travelling along travel_direction, from solutions at the
        reference tangent (default: joint_solutions[patch]; pass a (m, 7) array of null-space samples to turn all)."""
        reference = self.joint_solutions[patch] if reference_solutions is None else reference_solutions
        return arm.rotate_about_tool_z(reference, self.yaw_of(patch, travel_direction))


# Null-space samples searched for a configuration whose arm links are clear where the first IK solution's are not.
FREE_ARM_SAMPLES = 12


def reach_patches(patches: SurfacePatches, arm: Pr2RightArm, rng: np.random.Generator,
                  ik_restarts: int = 8, arm_collision: ArmCollision | None = None,
                  sweep: SpongeSweep | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(reachable mask, joint solutions with NaN rows where unreachable, reference tangents) of every patch.

    Each IK starts from the solution of the nearest patch already reached (neighbouring patches have nearby
    solutions, so most solves converge in a few iterations), then tries random restarts. With arm_collision a
    solution counts only when no arm link is in the scene; where the first one is, the self-motion through it
    is searched (FREE_ARM_SAMPLES uniform null-space samples) for one that is not. With sweep a patch counts only
    where the sponge can rest on it, along its reference tangent or across it, without entering another part
    (a face beside a wheel or under the cabin's overhang is no place for a 9 x 6 cm sponge)."""
    count = len(patches)
    tangents = np.array([reference_tangent(n) for n in patches.normals]).reshape(-1, 3)
    solutions = np.full((count, 7), np.nan)
    reached = np.zeros(count, bool)
    # Visit the patches outward from the one nearest the shoulder, so warm starts come from close by.
    shoulder = arm.forward(arm.middle_configuration())[:3, 3]
    order = np.argsort(np.linalg.norm(patches.centres - shoulder, axis=1))
    for patch in order:
        check_interrupted()
        if sweep is not None and not any(
                not sweep.pose_collides(surface_tool_pose(patches.centres[patch], patches.normals[patch], direction))
                for direction in (tangents[patch], np.cross(patches.normals[patch], tangents[patch]))):
            continue
        seed = None
        if reached.any():
            done = np.flatnonzero(reached)
            seed = solutions[done[np.argmin(np.linalg.norm(patches.centres[done] - patches.centres[patch], axis=1))]]
        target = surface_tool_pose(patches.centres[patch], patches.normals[patch], tangents[patch])
        q = arm.solve(target, rng, seed, restarts=ik_restarts)
        if q is not None and arm_collision is not None and arm_collision.colliding_mask(q).any():
            others = arm.null_space_samples(target, FREE_ARM_SAMPLES, rng, seed=q, placement="uniform")
            free = others[~arm_collision.colliding_mask(others)] if len(others) else others
            q = free[np.argmin(np.abs(wrapped_difference(q, free)).sum(axis=1))] if len(free) else None
        if q is not None:
            solutions[patch], reached[patch] = q, True
    return reached, solutions, tangents


def candidate_edges(centres: np.ndarray, nodes: np.ndarray, k: int, radius_m: float) -> np.ndarray:
    """(E x 2, i < j) patch index pairs: each node to its k nearest nodes within radius_m (Sec. 4.1.2)."""
    if len(nodes) < 2:
        return np.empty((0, 2), int)
    tree = cKDTree(centres[nodes])
    distances, neighbours = tree.query(centres[nodes], k=min(k + 1, len(nodes)), distance_upper_bound=radius_m)
    pairs = set()
    for row, (found, dist) in enumerate(zip(np.atleast_2d(neighbours), np.atleast_2d(distances))):
        for other, d in zip(found, dist):
            if np.isfinite(d) and other != row:
                a, b = nodes[row], nodes[other]
                pairs.add((min(a, b), max(a, b)))
    return np.array(sorted(pairs), int).reshape(-1, 2)


def build_euclidean_graph(patches: SurfacePatches, arm: Pr2RightArm, scene: CollisionScene,
                          parameters: GraphParameters = GraphParameters(),
                          rng: np.random.Generator | None = None) -> EuclideanGraph:
    """Sec. 4.1.2: reachable patches, k-nearest-neighbour edges within r, collision-checked sweeps, components."""
    rng = np.random.default_rng(0) if rng is None else rng
    started = time.perf_counter()
    arm_collision = ArmCollision(arm, scene) if parameters.check_arm_links else None
    sweep = SpongeSweep(arm, scene, parameters)
    reachable, solutions, tangents = reach_patches(patches, arm, rng, parameters.ik_restarts, arm_collision, sweep)
    reached_s = time.perf_counter()
    nodes = np.flatnonzero(reachable)
    candidates = candidate_edges(patches.centres, nodes, parameters.k, parameters.radius_m)
    free = np.ones(len(candidates), bool)
    for k, (i, j) in enumerate(candidates):
        if k % 32 == 0:
            check_interrupted()
        free[k] = not sweep.collides(patches.centres[i], patches.normals[i], patches.centres[j], patches.normals[j])
    swept_s = time.perf_counter()
    edges, rejected = candidates[free], candidates[~free]
    components = _components(len(patches), nodes, edges)
    lengths = np.linalg.norm(patches.centres[edges[:, 1]] - patches.centres[edges[:, 0]], axis=1) \
        if len(edges) else np.empty(0)
    timings = {"reachability_s": reached_s - started, "edges_s": swept_s - reached_s,
               "total_s": time.perf_counter() - started}
    return EuclideanGraph(patches, reachable, solutions, tangents, edges, lengths, rejected, components, parameters,
                          timings)


def _components(size: int, nodes: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, ...]:
    if len(nodes) == 0:
        return ()
    matrix = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(size, size)) if len(edges) else \
        coo_matrix((size, size))
    _, labels = connected_components(matrix, directed=False)
    groups = {}
    for node in nodes:
        groups.setdefault(labels[node], []).append(node)
    return tuple(sorted((np.array(g, int) for g in groups.values()), key=lambda g: (-len(g), g[0])))


def patch_ik_samples(graph: EuclideanGraph, arm: Pr2RightArm, count: int, rng: np.random.Generator,
                     patches=None, progress: Callable[[float], None] | None = None) -> dict[int, np.ndarray]:
    """Up to `count` null-space IK samples ((k, 7), 1 <= k <= count) of each reachable patch (or of `patches`) at
    its reference tangent: the clusters of the Joint-GTSP and the layers of the Curvature-GTSP (Sec. 4.1.3, 4.2).
    'centred' below 10 samples and 'uniform' from 10 on, as in the thesis (Sec. 4.4); a patch where sampling finds
    none keeps the graph's IK solution. EuclideanGraph.solution_for turns them to any travel direction. Whether a
    sample's arm links are clear depends on the travel direction too (the gripper turns with it): the planners
    check that where they use a sample (coverage_plan)."""
    placement = "centred" if count < 10 else "uniform"
    patches = np.flatnonzero(graph.reachable) if patches is None else np.asarray(patches, int)
    samples = {}
    for index, patch in enumerate(patches):
        check_interrupted()
        patch = int(patch)
        found = arm.null_space_samples(graph.tool_pose(patch), count, rng, seed=graph.joint_solutions[patch],
                                       placement=placement)
        samples[patch] = found if len(found) else graph.joint_solutions[patch][None, :]
        if progress is not None and (index % 16 == 0 or index == len(patches) - 1):
            progress((index + 1) / len(patches))
    return samples
