"""Coverage plans over a surface (thesis ch. 4): the planners of Sec. 4.1.3, 4.2 and 4.3 behind one call.

    plan_coverage(points, options, scenario)         a cloud (N x 3, world frame) and the scene it was seen in
                                                     -> patches -> graph -> plan
    plan_on_graph(graph, arm, options, scene=..., home_configuration=...)   the planners on a built graph

PlannerOptions holds every choice of how a plan is made (method, cost function, IK samples, seed, solver budget and
backend, Eq. 4.6's beta, the MotionParameters of the executed motion) and is validated once, where it is made. The
scene is the scenario description (cleanbot_models.scenario): its parts are the collision scene, its PR2 setup the
arm's base pose and home configuration, as a real robot would take them from its map and its own state. The cloud
comes from a sensor: the simulator's head camera (cleanbot_sim.object_scanner) or a real one.

Methods (METHODS, the table of planners by name):
  euclidean_tsp   Sec. 4.3: a TSP over the patch centres with the graph distance (Euclidean edge lengths, the
                  graph completed by all-pairs shortest paths); the sponge then points along the travel
                  direction and the joints come from the layered shortest path over the IK samples (Fig. 4.5),
                  as the thesis does for this baseline ("in the same way as for the Curvature-GTSP").
  curvature_gtsp  Sec. 4.2: an E-GTSP whose clusters are the patches and whose nodes are the sponge poses at the
                  ends of the patch's edges (x along the edge), with the Eq. 4.6 cost from a pose to the poses of
                  the patch it heads to; then the layered shortest path over the IK samples of each pose along
                  that order.
  joint_gtsp      Sec. 4.1.3: an E-GTSP whose clusters are the patches and whose nodes are the IK samples of every
                  edge-end pose, with the Eq. 4.2 or 4.3 cost from a sample to the samples of the patch its pose
                  heads to (Eq. 4.4). With more IK samples than first_step_ik_samples its solver starts from
                  the hierarchical plan (below), which it can only improve on.
  hierarchical_joint_gtsp
                  not in the thesis: Sec. 4.2's two steps with the Joint-GTSP as the first one. The Joint-GTSP
                  over first_step_ik_samples samples (default 1: the non-redundant arm of Sec. 4.4, seconds) gives
                  the poses, the layered shortest path over ik_samples samples the joints. Here Eq. 4.6 ordered
                  the poses poorly (docs/results.md#sec-4-2-steps); this first step measures the joints instead.
The sponge travels where it points (the heading rule): a GTSP node "on patch i, heading to k" has arcs only into
the nodes of patch k, so the graph is directed and every row of a GTSP plan points along the move to the next row,
as for the TSP (ch. 4 intro: the end effector is "orthogonal to the direction of travel"; Sec. 4.1.3:
"constraining the end effector orientation to the travel direction along the edge"; Sec. 4.2: Eq. 4.6's rotation
term is "the curvature of the path"). Eq. 4.4 read alone would join every node of i to every node of every
neighbour j, and let a row keep a heading towards k while the path leaves for j: measured on the chair and toy car
that left the sponge 70-90 degrees off its motion on average and let the Joint-GTSP choose the wrist roll freely
(issue 16; heading_travel_angles_deg measures it on any plan).
In all of them the costs between nodes that no arc joins are infinite (Eq. 4.4) and the graph is completed by all-pairs
shortest paths (Sec. 4.1.3, Floyd-Warshall there, Dijkstra from every node here: same distances, sparse graph); a
tour leg that takes such a shortcut is expanded back into the path through the intermediate patches, so the sponge
moves only along collision-checked edges.

Choices the thesis leaves open:
- Components: every connected component of the reachable patches is planned on its own (Sec. 4.1.2), largest
  first, then greedily the cheapest next entry by the method's own measure (TSP: distance between the patch
  centres; GTSPs: the cost function between the joints), joined by collision-checked transfers (arm_motion: retreat
  along the normal, a joint-space or Cartesian line, approach). A single patch is a tap. Figures: task time,
  effort and euclidean_distance_m are those of the whole executed motion (dense legs and transfers, the sponge's
  path length along the forward kinematics); surface_* are the planned paths over the surface at the planner's
  rows (the thesis's table figures), transfer_* the share spent off the surface.
- Open paths: the sponge has no reason to return to where it started, so every tour is an open path (closed=False
  in the solver layer); the Fig. 4.5 source is free (any first IK sample) and the sink costs nothing.
- IK samples are computed once per patch at its reference tangent (null-space samples of Pr2RightArm) and turned
  to each travel direction by the wrist roll (Pr2RightArm.rotate_about_tool_z), which for the PR2 is exactly the
  rotation about the sponge's normal; a patch whose sampling finds nothing keeps the graph's own IK solution.
- Eq. 4.1 wraps only the continuous joints (see joint_costs); the joint trajectory is unwrapped on those joints so
  that interpolating between consecutive rows moves the short way, and times_s gives each leg the Eq. 4.3 time
  at the URDF velocity limits (what the arm can execute).
- Eq. 4.3's omega: the planners' task-time cost and the table figure surface_task_time_s take the thesis's
  omega = 2 rad/s for every joint (Sec. 4.4; options.joint_speed_rad_s, None: the URDF limits);
  surface_task_time_urdf_s is the same paths timed at the URDF limits, beside it.

calculation_time_s is the thesis's "time needed for solving for a coverage path given the Euclidean graph" (Sec.
4.4): IK sampling, cost construction, the tour solver and the layered shortest path, for every component, not the
patches and graph. motion_time_s is what this implementation adds after it and the thesis does not count: the dense
IK legs, the transfers between the components and the collision checks of the executed motion (arm_motion). Those
checks are executed_motion.judge_executed_motion at the plan's own MotionParameters: the same function judges an
execution of the plan on the arm (the coverage_planner node).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import Pr2RightArm, surface_tool_pose
from cleanbot_coverage.arm_motion import ComponentPath, Motion, MotionBuilder, MotionParameters, motion_timing
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.euclidean_graph import EuclideanGraph, GraphParameters, build_euclidean_graph, patch_ik_samples
from cleanbot_coverage.executed_motion import TouchTargets, judge_executed_motion
from cleanbot_coverage.interruption import check_interrupted
from cleanbot_coverage.joint_costs import COST_FUNCTIONS, DEFAULT_BETA, curvature_cost, effort, joint_cost, task_time
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.surface_patches import surface_patches
from cleanbot_coverage.tsp import GTSP_BACKENDS, solve_gtsp, solve_tsp
from cleanbot_models.scenario import Scenario

STAGES = ("patches", "graph", "inverse_kinematics", "solving", "trajectory")
# csgraph drops explicit zeros of a sparse matrix as "no edge": costs are floored at this so every edge stays one.
_SMALLEST_EDGE_COST = 1e-12
# "auto": LKH on the transformed GTSP (then the improver) up to AUTO_LKH_MAX_NODES nodes, the improver alone above.
# The heading rule makes the GTSPs directed; there the improver alone ended 4-7 % above LKH on the chair's
# Curvature-GTSP, and LKH's time grows steeply with the nodes: docs/results.md#gtsp-backend
DEFAULT_GTSP_BACKEND = "auto"
AUTO_LKH_MAX_NODES = 1200
# One run of the GTSP improver: more changed the figures by under 6 % at 3.5x the time: docs/results.md#gtsp-restarts
DEFAULT_GTSP_RESTARTS = 1
# Improver iterations per cluster (the layer's 25 is tuned on GTSPLIB): docs/results.md#gtsp-iterations-per-cluster
DEFAULT_GTSP_ITERATIONS_PER_CLUSTER = 10
# IK samples of the hierarchical Joint-GTSP's first step, and of the Joint-GTSP's warm start:
# docs/results.md#first-step-ik-samples
DEFAULT_FIRST_STEP_IK_SAMPLES = 1
# The share of a Joint-GTSP's time budget (when it has one) that its warm start may take.
WARM_START_BUDGET_SHARE = 0.2
# Most nodes of one component's Joint-GTSP: its all-pairs distances (float64) and predecessors (int32) take 12 bytes
# a pair, 0.77 GB at 8000 nodes; the toy car at 20 IK samples has 4160 (60 s of Dijkstra here).
DEFAULT_MAX_GTSP_NODES = 8000
# Sec. 4.4: "we assume a maximum velocity of omega = 2 for each joint" in the task time (Eq. 4.3).
THESIS_JOINT_SPEED_RAD_S = 2.0


Progress = Callable[[str, float], None]


class CoveragePlanningError(ValueError):
    """A cloud or request no coverage plan can be made from; the message says what was wrong."""


@dataclass(frozen=True)
class PlannerOptions:
    """How a coverage plan is made, validated once on construction (CoveragePlanningError says what is wrong).

    method: a name of METHODS. cost_function: "effort" (Eq. 4.2) or "task_time" (Eq. 4.3). ik_samples: null-space
    IK samples per patch (the Joint-GTSP's nodes, the layers of Fig. 4.5); for the hierarchical Joint-GTSP those of
    its second step, first_step_ik_samples those of its first (and of the Joint-GTSP's warm start). seed: the set
    cover's tie-breaking, the IK restarts and sampling, and the solver. time_limit_s: the tour solver's budget over
    all components, shared by their size (None: the solver's own). gtsp_backend, gtsp_restarts,
    gtsp_iterations_per_cluster: the solver layer's GTSP backend (tsp.GTSP_BACKENDS, or "auto": by the node
    count, DEFAULT_GTSP_BACKEND), independent runs of its improver and its iterations per cluster (at least 200 in
    all). beta: the Curvature-GTSP's weight of rotation against distance in Eq. 4.6 (distances in metres).
    joint_speed_rad_s: Eq. 4.3's omega for every joint in the planners' task-time cost and the table figures (the
    thesis's 2 rad/s; None: the URDF velocity limits).
    motion_parameters: how the executed motion is built and checked (arm_motion); a plan keeps them, and its
    execution is judged at them."""
    method: str
    cost_function: str = "task_time"
    ik_samples: int = 3
    first_step_ik_samples: int = DEFAULT_FIRST_STEP_IK_SAMPLES
    seed: int = 0
    time_limit_s: float | None = None
    gtsp_backend: str = DEFAULT_GTSP_BACKEND
    gtsp_restarts: int = DEFAULT_GTSP_RESTARTS
    gtsp_iterations_per_cluster: int = DEFAULT_GTSP_ITERATIONS_PER_CLUSTER
    beta: float = DEFAULT_BETA
    motion_parameters: MotionParameters = MotionParameters()
    max_gtsp_nodes: int = DEFAULT_MAX_GTSP_NODES
    joint_speed_rad_s: float | None = THESIS_JOINT_SPEED_RAD_S

    def __post_init__(self):
        if self.method not in METHODS:
            raise CoveragePlanningError(f"unknown method '{self.method}' (known: {', '.join(METHODS)})")
        if self.cost_function not in COST_FUNCTIONS:
            raise CoveragePlanningError(f"unknown cost function '{self.cost_function}' "
                                        f"(known: {', '.join(COST_FUNCTIONS)})")
        for name, least in (("ik_samples", 1), ("first_step_ik_samples", 1), ("gtsp_restarts", 1), ("seed", 0),
                            ("max_gtsp_nodes", 2), ("gtsp_iterations_per_cluster", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                raise CoveragePlanningError(f"{name} must be a whole number of at least {least}, got {value!r}")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise CoveragePlanningError(f"time_limit_s must be positive (None: the solver's own), "
                                        f"got {self.time_limit_s!r}")
        if self.gtsp_backend not in GTSP_BACKENDS + ("auto",):
            raise CoveragePlanningError(f"unknown GTSP backend '{self.gtsp_backend}' "
                                        f"(known: auto, {', '.join(GTSP_BACKENDS)})")
        if not 0.0 < self.beta < 1.0:   # Eq. 4.6 is a metric only for beta in (0, 1) (Sec. 4.2)
            raise CoveragePlanningError(f"beta must lie in (0, 1) for Eq. 4.6 to be a metric, got {self.beta!r}")
        if self.joint_speed_rad_s is not None and not (isinstance(self.joint_speed_rad_s, (int, float, np.floating))
                                                       and math.isfinite(self.joint_speed_rad_s)
                                                       and self.joint_speed_rad_s > 0):
            raise CoveragePlanningError(f"joint_speed_rad_s must be a positive number of rad/s (None: the URDF "
                                        f"limits), got {self.joint_speed_rad_s!r}")
        if not isinstance(self.motion_parameters, MotionParameters):
            raise CoveragePlanningError(f"motion_parameters must be MotionParameters, got "
                                        f"{type(self.motion_parameters).__name__}")

    def task_time_velocities(self, arm: Pr2RightArm) -> np.ndarray:
        """Eq. 4.3's omega_m per joint for these options: joint_speed_rad_s for all, or the arm's URDF limits."""
        if self.joint_speed_rad_s is None:
            return np.asarray(arm.limits.velocity_rad_s, float)
        return np.full(len(arm.limits.velocity_rad_s), float(self.joint_speed_rad_s))


@dataclass
class CoverageFigures:
    """The figures of Tables 4.1/4.2 for one plan.

    euclidean_distance_m, task_time_s and effort_rad are those of the whole executed motion (dense legs and
    transfers); surface_* those of the solver's paths over the surface, every component with two or more patches,
    at the planner's rows: the thesis's table figures and the solvers' objective, over the same patches for every
    method on one graph. calculation_time_s is the thesis's calculation time, motion_time_s the motion building
    after it (module docstring); transfer_* the part of task time and effort spent off the surface."""
    euclidean_distance_m: float
    task_time_s: float
    effort_rad: float
    calculation_time_s: float
    patch_count: int
    reachable_patch_count: int
    planned_patch_count: int                # patches the executed motion visits (all reachable ones unless a
                                            # component could not be reached by a free transfer)
    motion_time_s: float = 0.0
    component_count: int = 0
    planned_component_count: int = 0
    surface_distance_m: float = 0.0
    surface_task_time_s: float = 0.0        # at options.joint_speed_rad_s (the thesis's omega = 2 rad/s)
    surface_task_time_urdf_s: float = 0.0   # the same paths at the URDF velocity limits
    surface_effort_rad: float = 0.0
    transfer_task_time_s: float = 0.0
    transfer_effort_rad: float = 0.0
    checked_pose_count: int = 0             # sponge poses along the executed joint motion checked against the scene
    colliding_pose_count: int = 0           # ... of which intersect a part (0 for a plan that is safe to run)
    arm_checked_pose_count: int = 0         # arm configurations along the executed motion checked for its links
    arm_colliding_pose_count: int = 0       # ... of which put an arm link into a part (-1: links not checked)
    unconverged_waypoint_count: int = 0     # surface waypoints whose IK did not converge (joint-interpolated)



@dataclass
class CoveragePlan:
    options: PlannerOptions                # how it was planned (its motion_parameters judge its execution)
    patch_order: list[int]                 # patch indices in visiting order (repeats where the path passes through)
    patch_centres: np.ndarray              # (P, 3) all patches, world frame
    tool_poses: np.ndarray                 # (N, 4, 4) sponge poses along the path, world frame
    joint_names: tuple[str, ...]           # the 7 right-arm joints
    joint_positions: np.ndarray            # (N, 7)
    times_s: np.ndarray                    # (N,) from 0, increasing, respecting the URDF velocity limits
    figures: CoverageFigures
    row_patch: np.ndarray | None = None    # (N,) the patch under the sponge at each row, -1 between and off patches
    patch_normals: np.ndarray | None = None   # (P, 3) outward normals of all patches
    reachable: np.ndarray | None = None    # (P,) bool: patches the arm reaches (the coverage target)
    surface_paths: list[ComponentPath] | None = None   # the solver's path of every component (figures.surface_*)
    graph_parameters: GraphParameters = GraphParameters()   # the graph's, whose sponge sweep checked the motion

    @property
    def method(self) -> str:
        return self.options.method

    @property
    def cost_function(self) -> str:
        return self.options.cost_function

    @property
    def ik_samples(self) -> int:
        return self.options.ik_samples

    def touch_targets(self) -> TouchTargets:
        """The reachable patches (the coverage target, Sec. 4.1.2), flagged where the plan visits them: what an
        execution of the plan is judged against (executed_motion)."""
        reachable = np.flatnonzero(np.asarray(self.reachable, bool))
        return TouchTargets(np.asarray(self.patch_centres, float)[reachable],
                            np.asarray(self.patch_normals, float)[reachable],
                            np.isin(reachable, np.asarray(self.patch_order, int)))


# --- entry points ---------------------------------------------------------------------------------------------
def arm_for_scenario(scenario: Scenario) -> Pr2RightArm:
    """The PR2 right arm at the scenario's base pose and torso height."""
    setup = scenario.pr2
    if setup is None:
        raise CoveragePlanningError(f"scenario '{scenario.name}' has no PR2 to plan for")
    return Pr2RightArm(setup.base_xy_yaw, setup.torso_m)


def cloud_graph(points: np.ndarray, scenario: Scenario, arm: Pr2RightArm, seed: int, viewpoint=None,
                progress: Progress | None = None, parameters: GraphParameters = GraphParameters()
                ) -> tuple[EuclideanGraph, CollisionScene]:
    """The surface patches of a cloud (Sec. 4.1.1; normals towards viewpoint, default the PR2 head camera) and
    their Euclidean graph (Sec. 4.1.2), checked against the scenario's scene; returns the graph and that scene.
    seed drives the set cover's tie-breaking and the IK restarts; parameters: the graph's (k, radius, checks).
    What plan_coverage plans on, and the common input of the benchmarks and the planner tests."""
    report = _reporter(progress)
    if viewpoint is None:
        viewpoint = arm.head_camera_position(scenario.pr2.head_pan_tilt)
    rng = np.random.default_rng(seed)
    report("patches", 0.0)
    try:
        patches = surface_patches(points, viewpoint, rng=rng)
    except ValueError as error:
        raise CoveragePlanningError(str(error)) from error
    report("patches", 1.0)
    report("graph", 0.0)
    scene = CollisionScene.from_scenario(scenario)
    graph = build_euclidean_graph(patches, arm, scene, parameters, rng=rng)
    report("graph", 1.0)
    return graph, scene


def plan_coverage(points: np.ndarray, options: PlannerOptions, scenario: Scenario, viewpoint=None,
                  progress: Progress | None = None) -> CoveragePlan:
    """A coverage plan of the cloud (N x 3, world frame) for the PR2 right arm of the scenario, which also gives the
    collision scene and the arm's home configuration; the cloud was seen from viewpoint (default: the PR2 head
    camera). progress(stage, fraction) is called with the stages of STAGES. CoveragePlanningError on a cloud or
    scene no plan can be made from."""
    points = _check_cloud(points)
    arm = arm_for_scenario(scenario)
    graph, scene = cloud_graph(points, scenario, arm, options.seed, viewpoint, progress)
    return plan_on_graph(graph, arm, options, scene=scene,
                         home_configuration=np.asarray(scenario.pr2.arm_start, float), progress=progress)


def plan_on_graph(graph: EuclideanGraph, arm: Pr2RightArm, options: PlannerOptions, *, scene: CollisionScene,
                  home_configuration: np.ndarray, patch_samples: Mapping[int, np.ndarray] | None = None,
                  sampling_time_s: float = 0.0, progress: Progress | None = None) -> CoveragePlan:
    """The planner options.method on a built Euclidean graph, every component, joined by transfers (module
    docstring). scene: what the transfers and the executed motion are checked against (the graph's scene).
    home_configuration: the arm's joints away from the object, through which a transfer goes where no direct one
    is free (the scenario's arm_start). patch_samples: IK samples per patch computed beforehand (patch_ik_samples,
    the same for every method on one graph in the benchmark); their sampling_time_s is then counted in the
    calculation time, and patches missing from it are sampled here. The hierarchical Joint-GTSP samples its
    first step here (options.first_step_ik_samples, counted in the calculation time)."""
    report = _reporter(progress)
    if not graph.reachable.any():
        raise CoveragePlanningError(f"none of the {len(graph.reachable)} surface patches is reachable by the right "
                                    f"arm from the robot's base pose")
    method = METHODS[options.method]
    # The scene's collision models come with the graph: their set-up is not part of the calculation time.
    arm_collision = ArmCollision(arm, scene) if graph.parameters.check_arm_links else None
    started = time.perf_counter()
    reachable = np.concatenate(graph.components)
    report("inverse_kinematics", 0.0)
    if patch_samples is None:
        patch_samples = {}
    else:
        started -= sampling_time_s
    missing = [int(p) for p in reachable if int(p) not in patch_samples]
    if missing:
        patch_samples = {**patch_samples,
                         **patch_ik_samples(graph, arm, options.ik_samples, np.random.default_rng(options.seed),
                                            missing, lambda f: report("inverse_kinematics", f))}
    first_step_samples = None
    if method.samples_first_step:
        first_step_samples = (patch_samples if options.first_step_ik_samples == options.ik_samples else
                              patch_ik_samples(graph, arm, options.first_step_ik_samples,
                                               np.random.default_rng(options.seed), reachable))
    report("inverse_kinematics", 1.0)
    report("solving", 0.0)
    problem = ComponentProblem(graph, arm, options, patch_samples, arm_collision, first_step_samples)
    paths, done = [], 0
    for component in graph.components:
        share = None if options.time_limit_s is None else options.time_limit_s * len(component) / len(reachable)
        paths.append(component_path(problem, component, share))
        done += len(component)
        report("solving", done / len(reachable))
    calculation_time_s = time.perf_counter() - started
    report("trajectory", 0.0)
    motion_started = time.perf_counter()
    homes = [q for q in (hover_configuration(graph, arm), home_configuration) if q is not None]
    builder = MotionBuilder(graph, arm, SpongeSweep(arm, scene, graph.parameters), options.motion_parameters, homes,
                            arm_collision)
    motion, visited = builder.build(paths, method.entry_cost(problem))
    plan = _assemble(graph, arm, builder, options, motion, paths, len(set(visited)))
    plan.figures.calculation_time_s = calculation_time_s
    plan.figures.motion_time_s = time.perf_counter() - motion_started
    report("trajectory", 1.0)
    return plan


@dataclass(frozen=True)
class ComponentProblem:
    """What every planner of METHODS plans a component with: the graph and the arm, the options, the IK samples
    per patch (and the hierarchical Joint-GTSP's first-step samples, None: patch_samples), and the arm's link
    check (None: the sponge alone, as in the thesis)."""
    graph: EuclideanGraph
    arm: Pr2RightArm
    options: PlannerOptions
    patch_samples: Mapping[int, np.ndarray]
    arm_collision: ArmCollision | None = None
    first_step_samples: Mapping[int, np.ndarray] | None = None

    def cost(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The options' joint cost between configurations (Eq. 4.2 effort or Eq. 4.3 task time)."""
        return joint_cost(self.options.cost_function, a, b, self.options.task_time_velocities(self.arm),
                          self.arm.limits.continuous)


def component_path(problem: ComponentProblem, component, time_limit_s: float | None) -> ComponentPath:
    """The planner problem.options.method on one connected component: its poses and joints. A single patch is one
    pose at its reference tangent with its first IK sample whose arm links are clear, if any is (a tap). With an
    arm_collision, configurations that put an arm link into the scene are no nodes of the GTSP or the layered graph,
    where a pose has others. time_limit_s: the component's share of the solver budget."""
    if len(component) == 1:
        patch = int(component[0])
        samples = problem.patch_samples[patch]
        clear = (np.ones(len(samples), bool) if problem.arm_collision is None
                 else ~problem.arm_collision.colliding_mask(samples))
        return ComponentPath([(patch, problem.graph.reference_tangents[patch])],
                             samples[int(np.argmax(clear))][None].copy())
    return METHODS[problem.options.method].plan_component(problem, component, time_limit_s)


def joints_along_poses(graph: EuclideanGraph, arm: Pr2RightArm, poses: list[tuple[int, np.ndarray]],
                       patch_samples: Mapping[int, np.ndarray], cost: Callable,
                       arm_collision: ArmCollision | None = None) -> np.ndarray:
    """Sec. 4.2's second step (Fig. 4.5) on a sequence of (patch, travel direction) poses: one layer of IK samples
    per pose (the patch's samples turned to the direction), the cheapest configuration per layer (m, 7). Used by
    the TSP and the Curvature-GTSP, and by the benchmarks on any planner's poses."""
    layers = [arm.rotate_about_tool_z(patch_samples[p], graph.yaw_of(p, d)) for p, d in poses]
    usable = None if arm_collision is None else (lambda q: not arm_collision.colliding_mask(q)[0])
    return np.array([layers[k][i] for k, i in enumerate(layered_shortest_path(layers, cost, usable=usable))])


def hover_configuration(graph: EuclideanGraph, arm: Pr2RightArm, heights_m=(0.25, 0.15, 0.1)) -> np.ndarray | None:
    """Joints that hold the sponge face down over the middle of the reachable patches, at the first of heights_m
    above the highest one that IK reaches (the chair's backrest top needs 0.1 m): a home for transfers that no
    straight motion joins (arm_motion.MotionBuilder); None where IK reaches none."""
    centres = graph.patches.centres[graph.reachable]
    highest = int(np.flatnonzero(graph.reachable)[np.argmax(centres[:, 2])])
    for height in heights_m:
        above = np.append(centres[:, :2].mean(axis=0), centres[:, 2].max() + height)
        pose = surface_tool_pose(above, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
        q = arm.solve(pose, np.random.default_rng(0), seed=graph.joint_solutions[highest])
        if q is not None:
            return q
    return None


# --- Sec. 4.3: Euclidean TSP --------------------------------------------------------------------------------------
def euclidean_tsp_path(graph: EuclideanGraph, component, seed: int, time_limit_s: float | None) -> list[int]:
    """Patch indices along the open TSP path over the component's patch centres, shortcuts expanded."""
    component = np.asarray(component, int)
    local = {int(p): i for i, p in enumerate(component)}
    rows, cols, weights = [], [], []
    for (i, j), length in zip(graph.edges, graph.edge_lengths_m):
        if int(i) in local and int(j) in local:
            rows += [local[int(i)], local[int(j)]]
            cols += [local[int(j)], local[int(i)]]
            weights += [max(length, _SMALLEST_EDGE_COST)] * 2
    distances, predecessors = _all_pairs(rows, cols, weights, len(component))
    tour = solve_tsp(distances, closed=False, time_limit_s=time_limit_s, seed=seed)
    return [int(component[v]) for v in _expand(tour.order, predecessors)]


def travel_poses(graph: EuclideanGraph, patch_path: list[int]) -> list[tuple[int, np.ndarray]]:
    """(patch, travel direction) along a patch path: towards the next patch, the last one keeps its arrival
    direction (Sec. 4.3: "after the tour construction, we compute the end effector orientation")."""
    centres = graph.patches.centres
    poses = []
    for k, patch in enumerate(patch_path):
        if k + 1 < len(patch_path):
            direction = centres[patch_path[k + 1]] - centres[patch]
        else:
            direction = centres[patch] - centres[patch_path[k - 1]]
        if not _is_travel_direction(graph, patch, direction):
            direction = poses[-1][1] if poses else graph.reference_tangents[patch]
        if not _is_travel_direction(graph, patch, direction):
            direction = graph.reference_tangents[patch]
        poses.append((patch, direction))
    return poses


def _is_travel_direction(graph: EuclideanGraph, patch: int, direction: np.ndarray) -> bool:
    normal = graph.patches.normals[patch]
    tangential = direction - (direction @ normal) * normal
    return bool(np.linalg.norm(tangential) > 1e-9 * max(1.0, np.linalg.norm(direction)))


# --- the GTSP graphs: sponge poses at the ends of the Euclidean edges ----------------------------------------------
@dataclass(frozen=True)
class EdgeEndPoses:
    """The nodes of the Curvature-GTSP (Sec. 4.2, Fig. 4.3c): for every edge {i, j} of the component, the sponge on
    patch i with x towards j, and on j with x towards i. patch[k], toward[k] (the patch it heads to), direction[k],
    rotation[k] (3x3, world) describe node k; clusters[c] holds the nodes of the component's c-th patch."""
    patch: np.ndarray
    toward: np.ndarray
    direction: np.ndarray
    rotation: np.ndarray
    clusters: list[np.ndarray]
    edges: np.ndarray          # the component's Euclidean edges (E x 2 patch indices)

    @staticmethod
    def of(graph: EuclideanGraph, component) -> EdgeEndPoses:
        members = set(int(p) for p in component)
        edges = np.array([e for e in graph.edges if int(e[0]) in members and int(e[1]) in members], int).reshape(-1, 2)
        patch, toward, direction, rotation = [], [], [], []
        centres = graph.patches.centres
        for i, j in edges:
            for here, there in ((i, j), (j, i)):
                travel = centres[there] - centres[here]
                patch.append(int(here))
                toward.append(int(there))
                direction.append(travel)
                rotation.append(graph.tool_pose(int(here), travel)[:3, :3])
        patch = np.array(patch, int)
        clusters = [np.flatnonzero(patch == p) for p in component if np.any(patch == p)]
        return EdgeEndPoses(patch, np.array(toward, int), np.array(direction).reshape(-1, 3),
                            np.array(rotation).reshape(-1, 3, 3), clusters, edges)

    def by_patch(self) -> dict[int, np.ndarray]:
        return {int(self.patch[c[0]]): c for c in self.clusters}


def curvature_gtsp_path(graph: EuclideanGraph, nodes: EdgeEndPoses, beta: float, seed: int,
                        time_limit_s: float | None, backend: str = DEFAULT_GTSP_BACKEND,
                        restarts: int = DEFAULT_GTSP_RESTARTS,
                        iterations_per_cluster: int = DEFAULT_GTSP_ITERATIONS_PER_CLUSTER
                        ) -> list[tuple[int, np.ndarray]]:
    """Sec. 4.2, first step: the E-GTSP over the edge-end poses with the Eq. 4.6 cost from each pose to the poses
    of the patch it heads to (the heading rule, module docstring; infinite otherwise, Eq. 4.4, then completed by
    shortest paths); the poses along its open path."""
    centres = graph.patches.centres

    def cost(a, b):
        return curvature_cost(centres[nodes.patch[a]][:, None], nodes.rotation[a][:, None],
                              centres[nodes.patch[b]][None, :], nodes.rotation[b][None, :], beta)
    rows, cols, weights = _travel_arcs(nodes, [np.array([k]) for k in range(len(nodes.patch))], nodes.by_patch(),
                                       cost)
    distances, predecessors = _all_pairs(rows, cols, weights, len(nodes.patch))
    tour = solve_gtsp(distances, [list(c) for c in nodes.clusters], closed=False, time_limit_s=time_limit_s,
                      backend=_gtsp_backend(backend, len(distances)), restarts=restarts,
                      improvement_iterations=_gtsp_iterations(nodes.clusters, iterations_per_cluster),
                      seed=seed)
    return [(int(nodes.patch[k]), nodes.direction[k]) for k in _expand(tour.order, predecessors)]


def joint_gtsp_path(graph: EuclideanGraph, arm: Pr2RightArm, nodes: EdgeEndPoses,
                    patch_samples: Mapping[int, np.ndarray], cost: Callable, seed: int,
                    time_limit_s: float | None, backend: str = DEFAULT_GTSP_BACKEND,
                    restarts: int = DEFAULT_GTSP_RESTARTS, arm_collision: ArmCollision | None = None,
                    max_nodes: int = DEFAULT_MAX_GTSP_NODES, warm_start: ComponentPath | None = None,
                    iterations_per_cluster: int = DEFAULT_GTSP_ITERATIONS_PER_CLUSTER
                    ) -> tuple[list[tuple[int, np.ndarray]], np.ndarray]:
    """Sec. 4.1.3: the E-GTSP whose nodes are the IK samples of every edge-end pose (clusters: patches) with the
    joint cost (Eq. 4.2 or 4.3) from each sample to the samples of the patch its pose heads to (Eq. 4.4 with the
    heading rule, module docstring); poses and joints along its path. warm_start: a path over the same edge-end
    poses (the hierarchical plan over fewer samples) whose rows start the solver, so that the tour is no costlier.
    CoveragePlanningError when it would have more than max_nodes nodes (before any large matrix is made)."""
    node_count = sum(len(patch_samples[int(p)]) for p in nodes.patch)
    if node_count > max_nodes:
        raise CoveragePlanningError(
            f"the Joint-GTSP of a component of {len(nodes.clusters)} patches would have {node_count} nodes (IK "
            f"samples x {len(nodes.patch)} edge-end poses), more than max_gtsp_nodes = {max_nodes}: its all-pairs "
            f"matrices would take {12 * node_count ** 2 / 1e9:.1f} GB. Ask for fewer IK samples, or for "
            f"hierarchical_joint_gtsp (its Joint-GTSP uses first_step_ik_samples)")
    configuration, pose_of = [], []
    for k in range(len(nodes.patch)):
        patch = int(nodes.patch[k])
        turned = arm.rotate_about_tool_z(patch_samples[patch], graph.yaw_of(patch, nodes.direction[k]))
        if arm_collision is not None:   # only clear configurations, where the pose has any
            clear = ~arm_collision.colliding_mask(turned)
            turned = turned[clear] if clear.any() else turned
        configuration.append(turned)
        pose_of += [k] * len(turned)
    configuration = np.vstack(configuration)
    pose_of = np.array(pose_of, int)
    samples_of_pose = [np.flatnonzero(pose_of == k) for k in range(len(nodes.patch))]
    by_patch = nodes.by_patch()
    samples_of_patch = {p: np.concatenate([samples_of_pose[k] for k in poses]) for p, poses in by_patch.items()}
    rows, cols, weights = _travel_arcs(nodes, samples_of_pose, samples_of_patch,
                                       lambda a, b: cost(configuration[a][:, None], configuration[b][None, :]))
    distances, predecessors = _all_pairs(rows, cols, weights, len(configuration))
    clusters = [list(samples_of_patch[int(nodes.patch[c[0]])]) for c in nodes.clusters]
    initial = None
    if warm_start is not None:
        initial = [_node_of_row(nodes, samples_of_pose, configuration, patch, direction, q)
                   for (patch, direction), q in zip(warm_start.poses, warm_start.joints)]
    tour = solve_gtsp(distances, clusters, closed=False, time_limit_s=time_limit_s,
                      backend=_gtsp_backend(backend, len(distances)),
                      restarts=restarts, improvement_iterations=_gtsp_iterations(clusters, iterations_per_cluster),
                      seed=seed,
                      initial_tour=initial)
    path = _expand(tour.order, predecessors)
    poses = [(int(nodes.patch[pose_of[v]]), nodes.direction[pose_of[v]]) for v in path]
    return poses, configuration[path]


def _node_of_row(nodes: EdgeEndPoses, samples_of_pose: list[np.ndarray], configuration: np.ndarray, patch: int,
                 direction: np.ndarray, q: np.ndarray) -> int:
    """The Joint-GTSP node of a path row: the edge-end pose of that patch and direction, its sample nearest to q."""
    poses = np.flatnonzero((nodes.patch == patch) & np.all(np.isclose(nodes.direction, direction), axis=1))
    if len(poses) == 0:
        raise ValueError(f"no edge-end pose on patch {patch} along {direction}")
    candidates = samples_of_pose[int(poses[0])]
    return int(candidates[np.argmin(np.abs(configuration[candidates] - q).sum(axis=1))])


def _travel_arcs(nodes: EdgeEndPoses, of_pose: list[np.ndarray], of_patch: Mapping[int, np.ndarray],
                 cost: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The GTSP's arcs under the heading rule (module docstring): the graph nodes of_pose[k] of the edge-end pose k
    ("on patch i, heading to j") are joined to every graph node of_patch[j], weighted cost(a, b) (an (|a|, |b|)
    matrix), and to nothing else. Returns rows, cols and weights of the directed graph."""
    rows, cols, weights = [], [], []
    for k, target in enumerate(nodes.toward):
        a, b = of_pose[k], of_patch[int(target)]
        d = np.maximum(np.asarray(cost(a, b), float).reshape(len(a), len(b)), _SMALLEST_EDGE_COST)
        aa, bb = np.meshgrid(a, b, indexing="ij")
        rows.append(aa.ravel())
        cols.append(bb.ravel())
        weights.append(d.ravel())
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)


def heading_travel_angles_deg(graph: EuclideanGraph, poses: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """The angle (degrees) between each row's sponge heading and its move to the next row's patch, both projected
    into the row's patch tangent plane; one per move between distinct patches (issue 16: near 0 when the sponge
    travels where it points)."""
    centres, normals = graph.patches.centres, graph.patches.normals
    angles = []
    for (patch, direction), (following, _) in zip(poses, poses[1:]):
        if patch == following:
            continue
        heading = graph.tool_pose(patch, direction)[:3, 0]     # the sponge's x: its travel direction
        move = centres[following] - centres[patch]
        move = move - (move @ normals[patch]) * normals[patch]
        if np.linalg.norm(move) < 1e-9:     # straight along the normal: no direction in the plane
            continue
        cosine = heading @ move / max(np.linalg.norm(heading) * np.linalg.norm(move), 1e-12)
        angles.append(math.degrees(math.acos(min(1.0, max(-1.0, float(cosine))))))
    return np.array(angles)


# --- Sec. 4.2, second step: the layered source-to-sink graph of Fig. 4.5 ------------------------------------------
def layered_shortest_path(layers: list[np.ndarray], cost: Callable[[np.ndarray, np.ndarray], np.ndarray],
                          start_configuration: np.ndarray | None = None,
                          usable: Callable[[np.ndarray], bool] | None = None) -> list[int]:
    """The index of one configuration per layer minimising the summed cost between consecutive layers (Fig. 4.5).

    Every node of layer l is joined forward to every node of layer l + 1; the source is start_configuration (the
    arm's current joints; None: a free start) and the sink is joined to the last layer at no cost. The graph is a
    DAG in layers, so dynamic programming over the layers gives the same path as the thesis's Dijkstra, in
    O(L m^2).

    usable(q): whether a configuration may be a node (the arm's links clear of the scene). It is asked lazily, of
    the chosen configurations only: an unusable one leaves its layer and the path is solved again, until every
    chosen configuration is usable or a layer has no usable one left (that layer then keeps all of its own)."""
    if not layers or any(len(layer) == 0 for layer in layers):
        raise ValueError("every layer needs at least one configuration")
    allowed = [np.ones(len(layer), bool) for layer in layers]
    verdict: dict[tuple[int, int], bool] = {}
    first = (np.zeros(len(layers[0])) if start_configuration is None else
             np.asarray(cost(np.asarray(start_configuration)[None, :], layers[0]), float).reshape(-1))
    steps = []
    for previous, layer in zip(layers, layers[1:]):
        check_interrupted()
        steps.append(cost(previous[:, None], layer[None, :]))
    while True:
        check_interrupted()
        choice = _layered_choice(first, steps, allowed)
        if usable is None:
            return choice
        rejected = False
        for k, i in enumerate(choice):
            if (k, i) not in verdict:
                verdict[k, i] = bool(usable(layers[k][i]))
            if not verdict[k, i] and allowed[k].sum() > 1:
                allowed[k][i] = False
                rejected = True
        if not rejected:
            return choice


def _layered_choice(first: np.ndarray, steps: list[np.ndarray], allowed: list[np.ndarray]) -> list[int]:
    """Dynamic programming over the layers: first[i] the cost into node i of layer 0, steps[l][i, j] from node i
    of layer l to node j of layer l + 1; nodes not allowed cost infinity."""
    best = np.where(allowed[0], first, np.inf)
    back = []
    for step, ok in zip(steps, allowed[1:]):
        total = best[:, None] + step
        back.append(np.argmin(total, axis=0))
        best = np.where(ok, total[back[-1], np.arange(step.shape[1])], np.inf)
    choice = [int(np.argmin(best))]
    for pointers in reversed(back):
        choice.append(int(pointers[choice[-1]]))
    return choice[::-1]


# --- the planners by name ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CoverageMethod:
    """One planner of METHODS. plan_component(problem, component, time_limit_s): its path over a connected
    component of two or more patches. entry_cost(problem): how it measures the way from one component path's end
    to another's start, by which the motion takes the components in turn (module docstring). samples_first_step:
    it orders its poses over IK samples of their own count (options.first_step_ik_samples)."""
    plan_component: Callable[[ComponentProblem, np.ndarray, float | None], ComponentPath]
    entry_cost: Callable[[ComponentProblem], Callable[[ComponentPath, ComponentPath], float]]
    samples_first_step: bool = False


def _layered_joints(problem: ComponentProblem, poses: list[tuple[int, np.ndarray]]) -> ComponentPath:
    """The poses with their joints from Sec. 4.2's second step over the patch samples (Fig. 4.5)."""
    return ComponentPath(poses, joints_along_poses(problem.graph, problem.arm, poses, problem.patch_samples,
                                                   problem.cost, problem.arm_collision))


def _plan_euclidean_tsp(problem: ComponentProblem, component, time_limit_s: float | None) -> ComponentPath:
    """Sec. 4.3: the TSP order of the patch centres, the sponge along the travel direction, then Fig. 4.5."""
    order = euclidean_tsp_path(problem.graph, component, problem.options.seed, time_limit_s)
    return _layered_joints(problem, travel_poses(problem.graph, order))


def _plan_curvature_gtsp(problem: ComponentProblem, component, time_limit_s: float | None) -> ComponentPath:
    """Sec. 4.2: the Eq. 4.6 E-GTSP over the edge-end poses, then Fig. 4.5 along its poses."""
    options = problem.options
    poses = curvature_gtsp_path(problem.graph, EdgeEndPoses.of(problem.graph, component), options.beta, options.seed,
                                time_limit_s, options.gtsp_backend, options.gtsp_restarts,
                                options.gtsp_iterations_per_cluster)
    return _layered_joints(problem, poses)


def _plan_joint_gtsp(problem: ComponentProblem, component, time_limit_s: float | None) -> ComponentPath:
    """Sec. 4.1.3: the E-GTSP over the IK samples of the edge-end poses; its nodes are the joints. With more samples
    than the first step's, the solver starts from the hierarchical plan (the Joint-GTSP over the first-step samples,
    then Fig. 4.5 over these), so more samples never give a costlier tour than that plan: from a cold start the
    directed problem's search ended above it (chair, 3 samples, seed 0: 42.5 s against 41.0 s; issue 16)."""
    options = problem.options
    nodes = EdgeEndPoses.of(problem.graph, component)
    warm = None
    if problem.first_step_samples is not None and problem.first_step_samples is not problem.patch_samples:
        warm = _plan_hierarchical_joint_gtsp(problem, component, None if time_limit_s is None else
                                             WARM_START_BUDGET_SHARE * time_limit_s, nodes)
        time_limit_s = None if time_limit_s is None else (1 - WARM_START_BUDGET_SHARE) * time_limit_s
    poses, joints = joint_gtsp_path(problem.graph, problem.arm, nodes, problem.patch_samples, problem.cost,
                                    options.seed, time_limit_s, options.gtsp_backend, options.gtsp_restarts,
                                    problem.arm_collision, options.max_gtsp_nodes, warm,
                                    options.gtsp_iterations_per_cluster)
    return ComponentPath(poses, np.asarray(joints))


def _plan_hierarchical_joint_gtsp(problem: ComponentProblem, component, time_limit_s: float | None,
                                  nodes: EdgeEndPoses | None = None) -> ComponentPath:
    """Sec. 4.2's two steps with the Joint-GTSP over the first-step samples as the first: its poses, then Fig. 4.5
    over the patch samples. nodes: the component's edge-end poses, when the caller has them."""
    options = problem.options
    first_step = problem.patch_samples if problem.first_step_samples is None else problem.first_step_samples
    nodes = EdgeEndPoses.of(problem.graph, component) if nodes is None else nodes
    poses, _ = joint_gtsp_path(problem.graph, problem.arm, nodes, first_step,
                               problem.cost, options.seed, time_limit_s, options.gtsp_backend, options.gtsp_restarts,
                               problem.arm_collision, options.max_gtsp_nodes,
                               iterations_per_cluster=options.gtsp_iterations_per_cluster)
    return _layered_joints(problem, poses)


def _entry_by_centre_distance(problem: ComponentProblem) -> Callable[[ComponentPath, ComponentPath], float]:
    """Sec. 4.3's objective: the shortest way between the patch centres to the next component."""
    centres = problem.graph.patches.centres

    def entry_cost(here: ComponentPath, there: ComponentPath) -> float:
        return float(np.linalg.norm(centres[there.poses[0][0]] - centres[here.poses[-1][0]]))
    return entry_cost


def _entry_by_joint_cost(problem: ComponentProblem) -> Callable[[ComponentPath, ComponentPath], float]:
    """The GTSPs' objective: the cost function between the last joints of one path and the first of the next."""
    def entry_cost(here: ComponentPath, there: ComponentPath) -> float:
        return float(problem.cost(here.joints[-1], there.joints[0]))
    return entry_cost


# The planners by name (module docstring); its keys are the method names every caller and the node accept.
METHODS: Mapping[str, CoverageMethod] = MappingProxyType({
    "euclidean_tsp": CoverageMethod(_plan_euclidean_tsp, _entry_by_centre_distance),
    "joint_gtsp": CoverageMethod(_plan_joint_gtsp, _entry_by_joint_cost, samples_first_step=True),
    "curvature_gtsp": CoverageMethod(_plan_curvature_gtsp, _entry_by_joint_cost),
    "hierarchical_joint_gtsp": CoverageMethod(_plan_hierarchical_joint_gtsp, _entry_by_joint_cost,
                                              samples_first_step=True),
})


# --- shared helpers ------------------------------------------------------------------------------------------
def _gtsp_backend(backend: str, node_count: int) -> str:
    """The solver layer's backend for a GTSP of node_count nodes: "auto" picks by size (DEFAULT_GTSP_BACKEND)."""
    if backend != "auto":
        return backend
    return "lkh" if node_count <= AUTO_LKH_MAX_NODES else "lns"


def _gtsp_iterations(clusters, per_cluster: int = DEFAULT_GTSP_ITERATIONS_PER_CLUSTER) -> int:
    return max(200, per_cluster * len(clusters))


_ALL_PAIRS_BLOCK = 64


def _all_pairs(rows, cols, weights, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4.4 completed: shortest-path distances between all nodes (infinite cost = no edge) and predecessors."""
    matrix = coo_matrix((np.asarray(weights, float), (np.asarray(rows, int), np.asarray(cols, int))),
                        shape=(size, size)).tocsr()
    # Dijkstra from a block of sources at a time: the same rows as all at once, and a chance to stop between
    # blocks (the Joint-GTSP's 4160 nodes of the toy car at 20 IK samples took 59 s in one call).
    distances = np.empty((size, size))
    predecessors = np.empty((size, size), np.int32)
    for start in range(0, size, _ALL_PAIRS_BLOCK):
        check_interrupted()
        sources = np.arange(start, min(size, start + _ALL_PAIRS_BLOCK))
        distances[sources], predecessors[sources] = shortest_path(matrix, method="D", directed=True,
                                                                  return_predecessors=True, indices=sources)
    if not np.isfinite(distances).all():
        raise CoveragePlanningError("the patch graph of the planned component is not connected")
    return distances, predecessors


def _expand(order, predecessors: np.ndarray) -> list[int]:
    """The tour's nodes with every leg replaced by its shortest path (the shortcuts of the completed graph)."""
    order = [int(v) for v in order]
    path = order[:1]
    for a, b in zip(order, order[1:]):
        leg = [b]
        while leg[-1] != a:
            leg.append(int(predecessors[a, leg[-1]]))
        path.extend(reversed(leg[:-1]))
    return path


def _assemble(graph: EuclideanGraph, arm: Pr2RightArm, builder: MotionBuilder, options: PlannerOptions,
              motion: Motion, paths: list[ComponentPath], planned_components: int) -> CoveragePlan:
    """Tool poses, unwrapped joints, Eq. 4.3 timing and the figures of Tables 4.1/4.2 for the motion."""
    continuous, velocity = arm.limits.continuous, arm.limits.velocity_rad_s
    keep, times_s, legs_rad = motion_timing(motion, arm)
    joints = np.array(motion.joints, float)[keep]
    joints[:, continuous] = np.unwrap(joints[:, continuous], axis=0)
    row_patch = np.array(motion.row_patch, int)[keep]
    transfer = np.array(motion.transfer, bool)[keep]
    centres = graph.patches.centres
    patch_order = []
    for patch in row_patch:
        if patch >= 0 and (not patch_order or patch_order[-1] != patch):
            patch_order.append(int(patch))
    # The figures of the thesis's tables are those of the solver's paths over the surface (surface_*), every
    # component's whether or not the motion reaches it, so that every method is measured on the same patches; the
    # others are those of the whole executed motion: dense legs plus transfers.
    surface_s = surface_urdf_s = surface_rad = surface_m = 0.0
    omega = options.task_time_velocities(arm)
    for path in paths:
        if len(path.joints) > 1:
            surface_s += float(task_time(path.joints[:-1], path.joints[1:], omega, continuous).sum())
            surface_urdf_s += float(task_time(path.joints[:-1], path.joints[1:], velocity, continuous).sum())
            surface_rad += float(effort(path.joints[:-1], path.joints[1:], continuous).sum())
            order = [p for p, _ in path.poses]
            surface_m += float(np.linalg.norm(np.diff(centres[order], axis=0), axis=1).sum())
    leg_s = np.diff(times_s)
    # The motion judged as the node judges its execution: one implementation of the checks (executed_motion).
    executed = judge_executed_motion(joints, arm, builder.sweep, builder.arm_collision, options.motion_parameters)
    figures = CoverageFigures(euclidean_distance_m=executed.sponge_distance_m, task_time_s=float(times_s[-1]),
                              effort_rad=float(legs_rad.sum()), calculation_time_s=0.0,
                              patch_count=len(graph.reachable), reachable_patch_count=int(graph.reachable.sum()),
                              planned_patch_count=len(set(patch_order)),
                              component_count=len(graph.components), planned_component_count=planned_components,
                              surface_distance_m=surface_m, surface_task_time_s=surface_s,
                              surface_task_time_urdf_s=surface_urdf_s,
                              surface_effort_rad=surface_rad,
                              transfer_task_time_s=float(leg_s[transfer[1:]].sum()),
                              transfer_effort_rad=float(legs_rad[transfer[1:]].sum()),
                              checked_pose_count=executed.checked_pose_count,
                              colliding_pose_count=executed.colliding_pose_count,
                              arm_checked_pose_count=executed.arm_checked_pose_count,
                              arm_colliding_pose_count=executed.arm_colliding_pose_count,
                              unconverged_waypoint_count=motion.unconverged_waypoints)
    return CoveragePlan(options=options, patch_order=patch_order, patch_centres=centres.copy(),
                        tool_poses=np.array(motion.targets)[keep].reshape(-1, 4, 4),
                        joint_names=tuple(arm.limits.names), joint_positions=joints, times_s=times_s,
                        figures=figures, row_patch=row_patch, patch_normals=graph.patches.normals.copy(),
                        reachable=graph.reachable.copy(), surface_paths=list(paths),
                        graph_parameters=graph.parameters)


def _check_cloud(points) -> np.ndarray:
    try:
        points = np.asarray(points, float)
    except (TypeError, ValueError) as error:
        raise CoveragePlanningError(f"the cloud is not an array of numbers: {error}") from error
    if points.size == 0:
        raise CoveragePlanningError("the cloud is empty")
    if points.ndim != 2 or points.shape[1] != 3:
        raise CoveragePlanningError(f"the cloud must be N x 3 points, got shape {points.shape}")
    finite = np.isfinite(points).all(axis=1)
    if not finite.any():
        raise CoveragePlanningError(f"all {len(points)} points of the cloud are NaN or infinite")
    if finite.sum() < 2:
        raise CoveragePlanningError("the cloud has a single valid point: no surface to cover")
    return points


def _reporter(progress: Progress | None) -> Progress:
    if progress is None:
        return lambda stage, fraction: None
    return lambda stage, fraction: progress(stage, float(min(1.0, max(0.0, fraction))))
