"""The Euclidean graph over the surface patches (thesis Sec. 4.1.2), and the object clouds of the simulator.

Nodes are the patches the arm reaches from its current base pose (IK of the sponge pose on the patch, with the
arm's links clear of the scene and the sponge resting on the patch without entering another part). Each
node is joined to its k nearest reachable neighbours within radius r by a straight edge, and an edge is kept only
when the sponge, swept along it, touches neither the object nor the rest of the scene (collision checks with coal,
the collision library that ships with pinocchio). The connected components are returned separately, since the
planners solve each on its own (Sec. 4.1.2, last paragraph).

The sponge is checked as a box the size of its face and thickness, lifted tool_clearance_m off the surface: on a
face the sponge rests on, that clearance is what separates touching (wiping) from passing through.

Object clouds (sample_object_cloud): the thesis planned on one Kinect view of each object (Sec. 4.4). Here the
surfaces of the scenario's boxes and cylinders are sampled on a regular grid and a point is kept when the line of
sight from the head camera reaches it unobstructed (ray tests in the simulator's own pybullet world of the
scenario, which holds the same boxes and cylinders the simulator renders). That gives the points a depth image
from the head would hold, without the renderer's pixel quantisation, and with exact ground truth.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import coal
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import Pr2RightArm, reference_tangent, surface_tool_pose, wrapped_difference
from cleanbot_coverage.surface_patches import SurfacePatches
from cleanbot_sim.scenario import ObjectPart, Scenario, obstacle_boxes

# The scenario's parts that make up each object to cover (config/scenarios/objects.yaml). The toy car's stand is
# an obstacle, not part of the car.
SCENARIO_OBJECTS = {"chair": ("chair_seat", "chair_back", "chair_leg_1", "chair_leg_2", "chair_leg_3", "chair_leg_4"),
                    "toy_car": ("car_body", "car_cabin", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")}


@dataclass(frozen=True)
class GraphParameters:
    """k / radius_m: the thesis's k = 8 nearest neighbours within r = 10 cm (Sec. 4.4).
    tool_clearance_m: how far the checked sponge box is lifted off the surface (see the module docstring).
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


# --- the scene ------------------------------------------------------------------------------------------------
def _part_rotation(part: ObjectPart) -> np.ndarray:
    # pybullet's getQuaternionFromEuler(rpy): roll about x, then pitch about y, then yaw about z, all fixed axes.
    return Rotation.from_euler("xyz", part.rpy).as_matrix()


def scene_parts(scenario: Scenario, include_floor: bool = True) -> list[ObjectPart]:
    """Every solid of the scenario as ObjectPart boxes and cylinders: walls and furniture (standing on the floor),
    the objects' parts, and optionally the floor as a 5 cm slab below z = 0."""
    parts = []
    for index, (centre, size, yaw) in enumerate(obstacle_boxes(scenario)):
        parts.append(ObjectPart(f"obstacle_{index}", "box", (centre[0], centre[1], size[2] / 2), tuple(size),
                                (0.0, 0.0, yaw)))
    parts.extend(scenario.objects)
    if include_floor:
        (x0, y0), (x1, y1) = scenario.floor_min, scenario.floor_max
        parts.append(ObjectPart("floor", "box", ((x0 + x1) / 2, (y0 + y1) / 2, -0.025), (x1 - x0, y1 - y0, 0.05)))
    return parts


class CollisionScene:
    """Boxes and cylinders (ObjectPart, as in the scenario files) in coal, queried with a box-shaped tool."""

    def __init__(self, parts: list[ObjectPart]):
        self.names, self._geometries, self._transforms, low, high = [], [], [], [], []
        for part in parts:
            if part.kind == "box":
                geometry = coal.Box(*part.size)
            elif part.kind == "cylinder":
                geometry = coal.Cylinder(part.size[0], part.size[1])   # both: axis along local z, centred
            else:
                raise ValueError(f"part '{part.name}': unknown kind '{part.kind}' (box or cylinder)")
            transform = coal.Transform3s(_part_rotation(part), np.asarray(part.center, float))
            shape = coal.CollisionObject(geometry, transform)
            shape.computeAABB()
            box = shape.getAABB()
            self.names.append(part.name)
            self._geometries.append(geometry)
            self._transforms.append(transform)
            low.append(np.array(box.min_))
            high.append(np.array(box.max_))
        self._low = np.array(low).reshape(-1, 3)
        self._high = np.array(high).reshape(-1, 3)
        self._request = coal.CollisionRequest()

    @classmethod
    def from_scenario(cls, scenario: Scenario, include_floor: bool = True) -> CollisionScene:
        return cls(scene_parts(scenario, include_floor))

    @property
    def box_low(self) -> np.ndarray:
        """(parts, 3) lower corners of the parts' axis-aligned bounding boxes."""
        return self._low

    @property
    def box_high(self) -> np.ndarray:
        return self._high

    def near(self, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """Indices of the parts whose bounding boxes overlap [low, high]."""
        return np.flatnonzero(np.all(self._low <= high, axis=1) & np.all(self._high >= low, axis=1))

    def near_each(self, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """(n, parts) mask: the parts whose bounding boxes overlap each of the n boxes [low[k], high[k]]."""
        low, high = np.asarray(low, float).reshape(-1, 3), np.asarray(high, float).reshape(-1, 3)
        return (np.all(self._low[None] <= high[:, None], axis=2)
                & np.all(self._high[None] >= low[:, None], axis=2))

    def colliding(self, tool: coal.CollisionGeometry, rotation: np.ndarray, position: np.ndarray,
                  candidates: np.ndarray | None = None) -> list[str]:
        """Names of the parts the tool (a coal geometry at rotation, position) intersects."""
        tool_transform = coal.Transform3s(rotation, position)
        hits = []
        for index in (range(len(self.names)) if candidates is None else candidates):
            result = coal.CollisionResult()
            if coal.collide(tool, tool_transform, self._geometries[index], self._transforms[index],
                            self._request, result):
                hits.append(self.names[index])
        return hits


class SpongeSweep:
    """The sponge as a coal box (face size x thickness), and the check of a straight move over the surface."""

    def __init__(self, arm: Pr2RightArm, scene: CollisionScene, parameters: GraphParameters):
        sponge = arm.sponge
        self.scene, self.parameters = scene, parameters
        self.box = coal.Box(sponge.face_size[0], sponge.face_size[1], sponge.thickness_m)
        # The box's centre, in the face frame: behind the face (face z points into the surface), lifted.
        self._centre_in_face = np.array([0.0, 0.0, -(sponge.thickness_m / 2 + parameters.tool_clearance_m)])
        self._reach = 0.5 * math.hypot(sponge.face_size[0], sponge.face_size[1], sponge.thickness_m) \
            + parameters.tool_clearance_m

    def poses(self, start_point, start_normal, end_point, end_normal) -> list[np.ndarray] | None:
        """Sponge poses along the straight edge (travel direction fixed, normal blended linearly), steps no longer
        than sweep_step_m nor turning more than sweep_step_rad; None when the normals are opposite."""
        start_point, end_point = np.asarray(start_point, float), np.asarray(end_point, float)
        travel = end_point - start_point
        turn = math.acos(np.clip(np.dot(start_normal, end_normal), -1.0, 1.0))
        steps = max(1, math.ceil(np.linalg.norm(travel) / self.parameters.sweep_step_m),
                    math.ceil(turn / self.parameters.sweep_step_rad))
        poses = []
        for t in np.linspace(0.0, 1.0, steps + 1):
            normal = (1 - t) * np.asarray(start_normal) + t * np.asarray(end_normal)
            if np.linalg.norm(normal) < 1e-6:
                return None
            try:
                poses.append(surface_tool_pose(start_point + t * travel, normal, travel))
            except ValueError:   # travelling along the normal: not a move over the surface
                return None
        return poses

    def collides(self, start_point, start_normal, end_point, end_normal) -> bool:
        poses = self.poses(start_point, start_normal, end_point, end_normal)
        if poses is None:
            return True
        centres = np.array([pose[:3, :3] @ self._centre_in_face + pose[:3, 3] for pose in poses])
        candidates = self.scene.near(centres.min(axis=0) - self._reach, centres.max(axis=0) + self._reach)
        if len(candidates) == 0:
            return False
        return any(self.scene.colliding(self.box, pose[:3, :3], centre, candidates)
                   for pose, centre in zip(poses, centres))

    def colliding_mask(self, poses: np.ndarray) -> np.ndarray:
        """Which of the sponge face poses (n, 4, 4) intersect a part of the scene: coal is asked only about the
        pose-part pairs whose bounding boxes overlap (a pose near a surface is near one or two parts)."""
        poses = np.asarray(poses, float).reshape(-1, 4, 4)
        colliding = np.zeros(len(poses), bool)
        if len(poses) == 0 or len(self.scene.names) == 0:
            return colliding
        centres = np.einsum("nij,j->ni", poses[:, :3, :3], self._centre_in_face) + poses[:, :3, 3]
        overlap = self.scene.near_each(centres - self._reach, centres + self._reach)
        for k in np.flatnonzero(overlap.any(axis=1)):
            colliding[k] = bool(self.scene.colliding(self.box, poses[k, :3, :3], centres[k],
                                                     np.flatnonzero(overlap[k])))
        return colliding

    def pose_collides(self, pose: np.ndarray) -> list[str]:
        """Names of the parts the sponge at this face pose intersects."""
        centre = pose[:3, :3] @ self._centre_in_face + pose[:3, 3]
        return self.scene.colliding(self.box, pose[:3, :3], centre)


# --- the graph --------------------------------------------------------------------------------------------------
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
    free = np.array([not sweep.collides(patches.centres[i], patches.normals[i], patches.centres[j], patches.normals[j])
                     for i, j in candidates], bool)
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
        patch = int(patch)
        found = arm.null_space_samples(graph.tool_pose(patch), count, rng, seed=graph.joint_solutions[patch],
                                       placement=placement)
        samples[patch] = found if len(found) else graph.joint_solutions[patch][None, :]
        if progress is not None and (index % 16 == 0 or index == len(patches) - 1):
            progress((index + 1) / len(patches))
    return samples


# --- object clouds from the scenario --------------------------------------------------------------------------
def object_parts(scenario: Scenario, object_name: str) -> list[ObjectPart]:
    """The parts of a named object: a key of SCENARIO_OBJECTS, or one part's own name."""
    by_name = {part.name: part for part in scenario.objects}
    if object_name in SCENARIO_OBJECTS:
        names = SCENARIO_OBJECTS[object_name]
    elif object_name in by_name:
        names = (object_name,)
    else:
        known = ", ".join(sorted(set(SCENARIO_OBJECTS) | set(by_name))) or "none"
        raise ValueError(f"scenario '{scenario.name}' has no object '{object_name}' (known: {known})")
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ValueError(f"scenario '{scenario.name}' lacks the parts {missing} of '{object_name}'")
    return [by_name[n] for n in names]


def sample_part_surface(part: ObjectPart, spacing_m: float) -> np.ndarray:
    """Points on the whole surface of a box or cylinder part, about spacing_m apart, in the world frame."""
    if part.kind == "box":
        local = _box_surface(np.asarray(part.size, float), spacing_m)
    elif part.kind == "cylinder":
        local = _cylinder_surface(part.size[0], part.size[1], spacing_m)
    else:
        raise ValueError(f"part '{part.name}': unknown kind '{part.kind}'")
    return local @ _part_rotation(part).T + np.asarray(part.center, float)


def _grid(length: float, spacing: float) -> np.ndarray:
    return np.linspace(-length / 2, length / 2, max(2, math.ceil(length / spacing) + 1))


def _box_surface(size: np.ndarray, spacing: float) -> np.ndarray:
    faces = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        gu, gv = np.meshgrid(_grid(size[u], spacing), _grid(size[v], spacing), indexing="ij")
        for sign in (-1.0, 1.0):
            face = np.empty((gu.size, 3))
            face[:, axis], face[:, u], face[:, v] = sign * size[axis] / 2, gu.ravel(), gv.ravel()
            faces.append(face)
    return np.vstack(faces)


def _cylinder_surface(radius: float, length: float, spacing: float) -> np.ndarray:
    angles = np.linspace(0, 2 * np.pi, max(8, math.ceil(2 * np.pi * radius / spacing)), endpoint=False)
    heights = _grid(length, spacing)
    a, h = np.meshgrid(angles, heights, indexing="ij")
    side = np.column_stack([radius * np.cos(a.ravel()), radius * np.sin(a.ravel()), h.ravel()])
    caps = [np.zeros((1, 2))]
    for ring_radius in np.linspace(0, radius, max(2, math.ceil(radius / spacing) + 1))[1:]:
        ring = np.linspace(0, 2 * np.pi, max(6, math.ceil(2 * np.pi * ring_radius / spacing)), endpoint=False)
        caps.append(np.column_stack([ring_radius * np.cos(ring), ring_radius * np.sin(ring)]))
    disc = np.vstack(caps)
    return np.vstack([side] + [np.column_stack([disc, np.full(len(disc), z)]) for z in (-length / 2, length / 2)])


def visible_from(scenario: Scenario, points: np.ndarray, viewpoint: np.ndarray, tolerance_m: float = 0.002) -> np.ndarray:
    """Mask of the points the line of sight from viewpoint reaches before anything else of the scene (ray tests
    in the simulator's pybullet world of the scenario; walls, furniture and object parts, no robot)."""
    from cleanbot_sim.bullet import pybullet as p
    from cleanbot_sim.world import BulletWorld

    world = BulletWorld(scenario, visuals=False, with_vacuum=False)
    try:
        offsets = points - viewpoint
        distances = np.linalg.norm(offsets, axis=1)
        beyond_m = 0.01   # rays end past the point so that the surface it lies on is hit
        ends = points + offsets / distances[:, None] * beyond_m
        visible = np.zeros(len(points), bool)
        batch = 8192   # below pybullet's limit on rays per rayTestBatch
        for start in range(0, len(points), batch):
            chunk = slice(start, start + batch)
            count = len(points[chunk])
            hits = p.rayTestBatch([viewpoint.tolist()] * count, ends[chunk].tolist(), physicsClientId=world.client)
            fraction = np.array([1.0 if hit[0] < 0 else hit[2] for hit in hits])
            visible[chunk] = fraction * (distances[chunk] + beyond_m) >= distances[chunk] - tolerance_m
        return visible
    finally:
        world.close()


def sample_object_cloud(scenario: Scenario, object_name: str, viewpoint, spacing_m: float = 0.01,
                        noise_std_m: float = 0.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """The cloud (N x 3) of a scenario object as seen from viewpoint: its parts' surfaces sampled spacing_m apart,
    only where the line of sight reaches them, plus optional Gaussian noise along every axis (a depth sensor's)."""
    if not spacing_m > 0:
        raise ValueError(f"spacing_m must be positive, got {spacing_m}")
    viewpoint = np.asarray(viewpoint, float).reshape(3)
    points = np.vstack([sample_part_surface(part, spacing_m) for part in object_parts(scenario, object_name)])
    points = np.unique(np.round(points, 6), axis=0)   # box edges are sampled by both faces that meet there
    points = points[visible_from(scenario, points, viewpoint)]
    if len(points) == 0:
        raise ValueError(f"no point of '{object_name}' is visible from {viewpoint.tolist()}")
    if noise_std_m > 0:
        rng = np.random.default_rng(0) if rng is None else rng
        points = points + rng.normal(0.0, noise_std_m, points.shape)
    return points
