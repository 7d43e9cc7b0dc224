"""Pose graph and its optimisation with gtsam (thesis Sec. 3.1.2).

Vertices are camera poses (4x4 homogeneous matrices in the map frame); edges are relative poses with a
6x6 information matrix in the (x, y, z, roll, pitch, yaw) order of geometry_msgs covariances. gtsam's Pose3
tangent space is ordered (rotation, translation), so information matrices are permuted on the way in.
PoseGraph is the container and its batch optimisation, IncrementalPoseGraph the online (iSAM2) mode, BackendGraph
what the graph_backend node keeps: whole updates checked before any part is applied, and frontend runs (restarts).
"""
from __future__ import annotations

import time
from collections import Counter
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
    """Vertices {key: initial pose} with their stamps, and the edges between them. Keys are unique: adding a key
    twice, a self-loop or an edge to an unknown vertex raises ValueError and changes nothing."""
    stamps: dict[int, float] = field(default_factory=dict)
    initial: dict[int, np.ndarray] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)

    def add_vertex(self, vertex_id: int, stamp_s: float, pose: np.ndarray) -> None:
        if vertex_id in self.initial:
            raise ValueError(f"vertex {vertex_id} is already in the graph")
        pose = checked_pose(vertex_id, pose)
        self.stamps[vertex_id] = checked_stamp(vertex_id, stamp_s)
        self.initial[vertex_id] = pose

    def add_edge(self, edge: Edge) -> None:
        check_edge(edge, self.initial)
        self.edges.append(edge)

    def optimise(self, robust_kernel: str = "none", kernel_parameter: float = 1.0,
                 max_iterations: int = 100) -> OptimisationResult:
        """Levenberg-Marquardt over all edges. The gauge: the first vertex of every connected part of the graph
        (a frontend run) is held by a tight isotropic prior (GAUGE_SIGMA). A hard constraint (Constrained.All)
        makes gtsam eliminate with QR instead of Cholesky: on a synthetic 300-pose graph with random loop closures
        97 s instead of 2.6 s, to the same poses within 1e-15 (benchmarks/slam_scaling.py measures the cost on
        long sequences). ValueError when gtsam cannot optimise the graph."""
        check_kernel(robust_kernel)
        if not self.initial:
            raise ValueError("the pose graph is empty")
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        for vertex, pose in self.initial.items():
            values.insert(vertex, gtsam.Pose3(pose))
        for anchor in component_anchors(self.initial, self.edges):
            graph.add(gauge_prior(anchor, self.initial[anchor]))
        for edge in self.edges:
            graph.add(between_factor(edge, robust_kernel, kernel_parameter))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(max_iterations)
        start = time.perf_counter()
        initial_error = graph.error(values)
        if not np.isfinite(initial_error):
            raise ValueError(f"the graph's initial error is {initial_error}: an edge or pose is out of range")
        try:
            optimiser = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
            result = optimiser.optimize()
        except RuntimeError as exc:   # gtsam's IndeterminantLinearSystemException and kin
            raise ValueError(f"gtsam could not optimise the graph: {_first_line(exc)}") from None
        seconds = time.perf_counter() - start
        poses = {vertex: result.atPose3(vertex).matrix() for vertex in self.initial}
        final_error = graph.error(result)
        if not np.isfinite(final_error) or not all(np.isfinite(p).all() for p in poses.values()):
            raise ValueError("the optimisation diverged (non-finite error or poses)")
        return OptimisationResult(poses, optimiser.iterations(), initial_error, final_error, seconds)


# What a vertex pose or an edge may hold: coordinates within 1000 km, and information matrices whose eigenvalues lie
# between 1e-9 (the frontend's identity edges use 1e-6) and 1e12 (a deviation of 1 micrometre or microradian, the
# gauge prior's own). Beyond them gtsam's errors overflow (an information of 1e300 made every later optimisation
# stop at 0 iterations and report success) or its linear systems become singular.
MAX_COORDINATE_M = 1e6
MIN_INFORMATION_EIGENVALUE = 1e-9
MAX_INFORMATION_EIGENVALUE = 1e12
EDGE_KINDS = {KIND_VISUAL: "visual", KIND_ODOMETRY: "odometry", KIND_IDENTITY: "identity"}
# iSAM2's Cholesky factorisation cannot take gtsam's hard constraints, and LM is far slower with them (optimise):
# the gauge is a very tight isotropic prior on each part's first vertex.
GAUGE_SIGMA = 1e-6


def gauge_prior(vertex: int, pose: np.ndarray) -> gtsam.PriorFactorPose3:
    return gtsam.PriorFactorPose3(vertex, gtsam.Pose3(pose), gtsam.noiseModel.Isotropic.Sigma(6, GAUGE_SIGMA))


def component_anchors(vertices, edges) -> list[int]:
    """The smallest vertex of every connected part of the graph (union-find over the edges)."""
    parent = {v: v for v in vertices}

    def root(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for edge in edges:
        a, b = root(edge.from_id), root(edge.to_id)
        if a != b:
            parent[max(a, b)] = min(a, b)
    return sorted({root(v) for v in parent})


def checked_stamp(vertex: int, stamp_s) -> float:
    stamp = float(stamp_s)
    if not np.isfinite(stamp):
        raise ValueError(f"vertex {vertex}: stamp {stamp} is not finite")
    return stamp


def checked_pose(vertex: int, pose, what: str | None = None) -> np.ndarray:
    """A finite rigid 4x4 transform within MAX_COORDINATE_M; ValueError naming `what` (default: the vertex)."""
    what = what or f"vertex {vertex}"
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise ValueError(f"{what}: pose must be a finite 4x4 matrix")
    rotation = pose[:3, :3]
    if (not np.allclose(pose[3], [0.0, 0.0, 0.0, 1.0]) or not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
            or np.linalg.det(rotation) < 0):
        raise ValueError(f"{what}: pose is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)")
    if np.abs(pose[:3, 3]).max() > MAX_COORDINATE_M:
        raise ValueError(f"{what}: translation {np.abs(pose[:3, 3]).max():.3g} m is beyond {MAX_COORDINATE_M:g} m")
    return pose


def check_edge(edge: Edge, vertices) -> None:
    """ValueError, saying what is wrong, for an edge the optimisation cannot take."""
    name = f"edge {edge.from_id}->{edge.to_id}"
    if edge.from_id == edge.to_id:
        raise ValueError(f"{name} is a self-loop: an edge must join two different vertices")
    for vertex in (edge.from_id, edge.to_id):
        if vertex not in vertices:
            raise ValueError(f"{name}: vertex {vertex} is not in the graph")
    if edge.kind not in EDGE_KINDS:
        raise ValueError(f"{name}: kind {edge.kind} is none of "
                         + ", ".join(f"{kind} ({label})" for kind, label in EDGE_KINDS.items()))
    checked_pose(edge.to_id, edge.relative, f"{name}: relative")
    information = np.asarray(edge.information, dtype=float)
    if information.size != 36 or not np.isfinite(information).all():
        raise ValueError(f"{name}: information matrix must be finite and positive definite (6x6)")
    information = information.reshape(6, 6)
    scale = np.abs(information).max()
    if np.abs(information - information.T).max() > 1e-9 * scale:
        raise ValueError(f"{name}: information matrix is not symmetric")
    eigenvalues = np.linalg.eigvalsh(information)
    if eigenvalues.min() <= 0:
        raise ValueError(f"{name}: information matrix must be finite and positive definite "
                         f"(smallest eigenvalue {eigenvalues.min():.3g})")
    if eigenvalues.min() < MIN_INFORMATION_EIGENVALUE or eigenvalues.max() > MAX_INFORMATION_EIGENVALUE:
        raise ValueError(f"{name}: information eigenvalues {eigenvalues.min():.3g}..{eigenvalues.max():.3g} are "
                         f"outside {MIN_INFORMATION_EIGENVALUE:g}..{MAX_INFORMATION_EIGENVALUE:g}")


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
    evaluates offline; a robot needs the map while it drives). An update is checked whole before iSAM2 sees it;
    should gtsam still fail on one, iSAM2 is rebuilt from the updates accepted before it, so a rejected update
    changes nothing."""

    GAUGE_SIGMA = GAUGE_SIGMA

    def __init__(self, robust_kernel: str = "none", kernel_parameter: float = 1.0, relinearize_threshold: float = 0.01,
                 extra_iterations: int = 1):
        check_kernel(robust_kernel)
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(relinearize_threshold)
        params.relinearizeSkip = 1   # check every update (default 10): a loop closure relinearises at once
        self._params = params
        self._isam = gtsam.ISAM2(params)
        self._kernel, self._parameter = robust_kernel, kernel_parameter
        # iSAM2 takes one Gauss-Newton step per update; after a loop closure one more brings it to the batch
        # optimum (1 mm -> 5e-7 m on the square-loop test).
        self._extra_iterations = extra_iterations
        self._accepted_factors = gtsam.NonlinearFactorGraph()
        self._accepted_values = gtsam.Values()
        self.stamps: dict[int, float] = {}
        self.edge_count = 0
        self.rebuilds = 0
        self._estimate: gtsam.Values | None = None

    def update(self, vertices: dict[int, tuple[float, np.ndarray]], edges: list[Edge]) -> float:
        """Add vertices {id: (stamp, initial pose)} and edges between known or new vertices; returns seconds.
        A new vertex that no edge of the update ties to an earlier one starts a part of its own, held by the gauge
        at its first vertex. ValueError, and nothing changed, for anything the graph cannot take."""
        start = time.perf_counter()
        new = {}
        for vertex, (stamp, pose) in vertices.items():
            if vertex in self.stamps:
                raise ValueError(f"vertex {vertex} is already in the graph")
            new[vertex] = (checked_stamp(vertex, stamp), checked_pose(vertex, pose))
        known = set(self.stamps) | set(new)
        for edge in edges:
            check_edge(edge, known)
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        for vertex, (_, pose) in new.items():
            values.insert(vertex, gtsam.Pose3(pose))
        for anchor in _unanchored_parts(new, edges):
            graph.add(gauge_prior(anchor, new[anchor][1]))
        for edge in edges:
            graph.add(between_factor(edge, self._kernel, self._parameter))
        try:
            self._isam.update(graph, values)
            for _ in range(self._extra_iterations):
                self._isam.update()
        except RuntimeError as exc:   # an indeterminant system, say: iSAM2's state is unknown now
            self._rebuild()
            raise ValueError(f"gtsam could not take the update: {_first_line(exc)}") from None
        self._accepted_factors.push_back(graph)
        self._accepted_values.insert(values)
        for vertex, (stamp, _) in new.items():
            self.stamps[vertex] = stamp
        self.edge_count += len(edges)
        self._estimate = None
        return time.perf_counter() - start

    def _rebuild(self) -> None:
        self.rebuilds += 1
        self._isam = gtsam.ISAM2(self._params)
        self._estimate = None
        if self.stamps:
            self._isam.update(self._accepted_factors, self._accepted_values)
            for _ in range(self._extra_iterations):
                self._isam.update()

    def poses(self) -> dict[int, np.ndarray]:
        if not self.stamps:
            return {}
        if self._estimate is None:
            self._estimate = self._isam.calculateEstimate()
        return {vertex: self._estimate.atPose3(vertex).matrix() for vertex in self.stamps}


def _unanchored_parts(new: dict, edges: list[Edge]) -> list[int]:
    """The smallest vertex of every part of the new vertices that the update's edges do not join to an old one."""
    old = object()
    parent = {v: v for v in new}

    def root(v):
        v = v if v in parent else old
        while v is not old and parent[v] != v:
            v = parent[v]
        return v

    for edge in edges:
        a, b = root(edge.from_id), root(edge.to_id)
        if a is not b:
            if b is old or (a is not old and b < a):
                a, b = b, a
            parent[b] = a   # the old graph, or else the smaller vertex, stays the root
    return sorted(v for v in new if root(v) is not old and root(v) == v)


@dataclass(frozen=True)
class Vertex:
    """A vertex as the frontend sends it: its id within the frontend's run, stamp, initial pose in the map."""
    id: int
    stamp_s: float
    pose: np.ndarray


@dataclass(frozen=True)
class AppliedUpdate:
    keys: dict[int, int]   # frontend vertex id -> graph key, for the vertices the update added
    run: int               # the frontend run the update belongs to, from 0
    new_run: bool          # the update began that run
    seconds: float         # online: the iSAM2 update; offline: 0


class BackendGraph:
    """The graph_backend's pose graph, fed whole frontend updates (thesis Sec. 3.1.2): offline, Levenberg-Marquardt
    when asked; online, iSAM2 at every update. Every update is checked as a whole before any part of it is
    applied, so a rejected one (UpdateRejected, a ValueError saying why) changes nothing.

    Frontend runs. A frontend numbers its vertices 0, 1, 2, ... (unique within one run, PoseGraphNode.msg); a
    restarted frontend begins again at 0. The backend keys vertices itself (0, 1, 2, ... in arrival order over
    all runs) and tells a restart from a duplicate so: an update that holds vertex 0 and none of whose edges
    reaches outside the update (the first frame of a run has nothing earlier to match) begins a new run; any
    other update that repeats a vertex id of the current run is a duplicate and rejected. The first update of an
    empty graph begins run 0 whatever its ids. Every vertex after a run's first must come with an edge that ties it
    to the run's earlier vertices, and edges join vertices of the current run only. Each run is held by the gauge
    at its first vertex; runs share the map frame only through those anchors (a frontend with odometry starts
    each run at its odometry pose, one without at the identity). All runs stay in the graph and the trajectory.
    """

    def __init__(self, online: bool = False, robust_kernel: str = "none", kernel_parameter: float = 1.0):
        check_kernel(robust_kernel)
        self.kernel, self.kernel_parameter = robust_kernel, kernel_parameter
        self.graph = PoseGraph()
        self.online = IncrementalPoseGraph(robust_kernel, kernel_parameter) if online else None
        self.run = -1
        self.run_of: dict[int, int] = {}        # graph key -> run
        self.frontend_id: dict[int, int] = {}   # graph key -> the frontend's vertex id
        self._run_keys: dict[int, int] = {}     # frontend vertex id -> graph key, current run
        self._next_key = 0

    def apply(self, vertices: list[Vertex], edges: list[Edge]) -> AppliedUpdate:
        """Check the whole update (class docstring), then add it; UpdateRejected, and nothing changed, else."""
        if not vertices and not edges:
            raise UpdateRejected("the update has neither vertices nor edges")
        ids = [v.id for v in vertices]
        repeated = [i for i, n in Counter(ids).items() if n > 1]
        if repeated:
            raise UpdateRejected(f"vertex {repeated[0]} appears {ids.count(repeated[0])} times in the update")
        for vertex in vertices:
            try:
                checked_stamp(vertex.id, vertex.stamp_s)
                checked_pose(vertex.id, vertex.pose)
            except ValueError as exc:
                raise UpdateRejected(str(exc)) from None
        new_run = bool(ids) and (not self.graph.initial or (
            0 in ids and all(e.from_id in ids and e.to_id in ids for e in edges)))
        run = self.run + 1 if new_run else self.run
        earlier = {} if new_run else self._run_keys
        for vertex in vertices:
            if vertex.id in earlier:
                raise UpdateRejected(
                    f"vertex {vertex.id} is already in the graph (run {run}): ids are unique within a frontend run, "
                    "and a restarted frontend begins again at vertex 0 with no edge to earlier vertices")
        # Keys in id order, so a run's first vertex (its anchor) has its smallest key.
        keys = {vertex_id: self._next_key + k for k, vertex_id in enumerate(sorted(ids))}

        def key(vertex_id: int) -> int | None:
            return keys[vertex_id] if vertex_id in keys else earlier.get(vertex_id)

        for edge in edges:
            try:
                check_edge(edge, _Known(key))
            except ValueError as exc:
                raise UpdateRejected(f"{exc} (run {run})") from None
        # A new run's anchor is its vertex 0 (for the first update of an empty graph, its smallest id).
        loose = _unreached(ids, {min(ids)} if new_run else earlier, edges)
        if loose:
            raise UpdateRejected(f"vertex {loose[0]} has no edge that ties it to the earlier vertices of run {run}: "
                                 "every vertex after a run's first needs one")
        translated = [Edge(key(e.from_id), key(e.to_id), e.relative, e.information, e.kind, e.inlier_count)
                      for e in edges]
        seconds = 0.0
        if self.online is not None:   # the one step that can still fail; it leaves nothing behind when it does
            try:
                seconds = self.online.update({keys[v.id]: (v.stamp_s, v.pose) for v in vertices}, translated)
            except ValueError as exc:
                raise UpdateRejected(str(exc)) from None
        for vertex in vertices:
            self.graph.add_vertex(keys[vertex.id], vertex.stamp_s, vertex.pose)
            self.run_of[keys[vertex.id]], self.frontend_id[keys[vertex.id]] = run, vertex.id
        self.graph.edges.extend(translated)
        if new_run:
            self.run, self._run_keys = run, dict(keys)
        else:
            self._run_keys.update(keys)
        self._next_key += len(keys)
        return AppliedUpdate(keys, run, new_run, seconds)

    def optimise(self, max_iterations: int = 100) -> OptimisationResult:
        return self.graph.optimise(self.kernel, self.kernel_parameter, max_iterations)

    def online_poses(self) -> dict[int, np.ndarray]:
        return self.online.poses() if self.online is not None else {}


class UpdateRejected(ValueError):
    pass


class _Known:
    """`vertex in known` for check_edge: the ids the update may name (its own and the current run's)."""

    def __init__(self, key):
        self._key = key

    def __contains__(self, vertex_id) -> bool:
        return self._key(vertex_id) is not None


def _unreached(vertices: list[int], sources, edges: list[Edge]) -> list[int]:
    """The vertices, other than the sources, that no chain of the edges joins to a source."""
    neighbours: dict[int, list[int]] = {}
    for edge in edges:
        neighbours.setdefault(edge.from_id, []).append(edge.to_id)
        neighbours.setdefault(edge.to_id, []).append(edge.from_id)
    frontier = [v for v in neighbours if v in sources]
    reached = set(frontier)
    while frontier:
        for other in neighbours[frontier.pop()]:
            if other not in reached:
                reached.add(other)
                frontier.append(other)
    return [v for v in sorted(vertices) if v not in reached and v not in sources]


def _first_line(exc: BaseException) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__
