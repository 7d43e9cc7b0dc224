"""The coverage planners (Sec. 4.1.3, 4.2, 4.3) on the simulator's chair, and against brute force on small cases."""
import dataclasses
import itertools

import numpy as np
import pytest
from scipy.sparse.csgraph import floyd_warshall

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_motion import MotionParameters
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.coverage_plan import (
    METHODS,
    CoveragePlanningError,
    EdgeEndPoses,
    PlannerOptions,
    arm_for_scenario,
    cloud_graph,
    heading_travel_angles_deg,
    joints_along_poses,
    layered_shortest_path,
    plan_coverage,
    plan_on_graph,
)
from cleanbot_coverage.euclidean_graph import build_euclidean_graph, patch_ik_samples
from cleanbot_coverage.executed_motion import judge_executed_motion
from cleanbot_coverage.joint_costs import effort, task_time
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.surface_patches import surface_patches
from cleanbot_coverage.touch import densify_joint_path
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, find_scenario
from cleanbot_sim.object_scanner import sample_object_cloud


@pytest.fixture(scope="module")
def chair():
    scenario = find_scenario(DEFAULT_PR2_SCENARIO)
    arm = arm_for_scenario(scenario)
    viewpoint = arm.head_camera_position(scenario.pr2.head_pan_tilt)
    cloud = sample_object_cloud(scenario, "chair", viewpoint, 0.01, 0.0, np.random.default_rng(0))
    patches = surface_patches(cloud, viewpoint, rng=np.random.default_rng(0))
    graph = build_euclidean_graph(patches, arm, CollisionScene.from_scenario(scenario), rng=np.random.default_rng(0))
    return scenario, arm, graph, cloud


def plan_on(scenario, graph, arm, method: str, patch_samples=None, **options):
    """plan_on_graph in the scenario's scene, from its PR2's home configuration."""
    return plan_on_graph(graph, arm, PlannerOptions(method=method, **options),
                         scene=CollisionScene.from_scenario(scenario), home_configuration=scenario.pr2.arm_start,
                         patch_samples=patch_samples)


def small_component(graph, size):
    """A connected piece of `size` patches of the largest component, as a graph of its own."""
    adjacency = graph.adjacency()
    chosen = [int(graph.components[0][0])]
    while len(chosen) < size:
        frontier = [int(j) for i in chosen for j in np.flatnonzero(adjacency[i]) if int(j) not in chosen]
        chosen.append(frontier[0])
    keep = np.array([i in chosen and j in chosen for i, j in graph.edges])
    return dataclasses.replace(graph, edges=graph.edges[keep], edge_lengths_m=graph.edge_lengths_m[keep],
                               components=(np.array(sorted(chosen)),))


def test_layered_shortest_path_matches_brute_force():
    rng = np.random.default_rng(3)
    layers = [rng.uniform(-3, 3, (count, 7)) for count in (3, 1, 4, 2, 3)]
    choice = layered_shortest_path(layers, effort)
    def total(indices):
        return sum(effort(layers[k][a], layers[k + 1][b]) for k, (a, b) in enumerate(zip(indices, indices[1:])))
    best = min(itertools.product(*[range(len(layer)) for layer in layers]), key=total)
    assert total(choice) == pytest.approx(total(best))


def test_layered_shortest_path_starts_at_the_current_joints_when_given():
    layers = [np.array([[0.0] * 7, [1.0] * 7]), np.array([[0.0] * 7, [1.0] * 7])]
    assert layered_shortest_path(layers, effort, start_configuration=np.ones(7)) == [1, 1]


def test_joint_gtsp_on_a_small_graph_matches_brute_force(chair):
    scenario, arm, graph, _ = chair
    small = small_component(graph, 4)
    samples = patch_ik_samples(small, arm, 2, np.random.default_rng(1), small.components[0])
    plan = plan_on(scenario, small, arm, "joint_gtsp", samples, cost_function="task_time", ik_samples=2)
    # Brute force: the same nodes (edge-end poses x IK samples), Eq. 4.4 costs from a node to the nodes of the patch
    # its pose heads to (the sponge travels where it points), at the thesis's omega = 2 rad/s, completed by
    # Floyd-Warshall; every order of the patches and every choice of one node per patch.
    nodes = EdgeEndPoses.of(small, small.components[0])
    configuration, patch_of, toward = [], [], []
    for k, patch in enumerate(nodes.patch):
        turned = arm.rotate_about_tool_z(samples[int(patch)], small.yaw_of(int(patch), nodes.direction[k]))
        configuration += list(turned)
        patch_of += [int(patch)] * len(turned)
        toward += [int(nodes.toward[k])] * len(turned)
        assert np.allclose(nodes.direction[k], small.patches.centres[nodes.toward[k]] - small.patches.centres[patch])
    configuration, patch_of, toward = np.array(configuration), np.array(patch_of), np.array(toward)
    costs = task_time(configuration[:, None], configuration[None, :], np.full(7, 2.0), arm.limits.continuous)
    costs[toward[:, None] != patch_of[None, :]] = np.inf
    completed = floyd_warshall(costs)
    patches = [int(p) for p in small.components[0]]
    best = np.inf
    for order in itertools.permutations(patches):
        for picks in itertools.product(*[np.flatnonzero(patch_of == p) for p in order]):
            best = min(best, sum(completed[a, b] for a, b in zip(picks, picks[1:])))
    assert plan.figures.surface_task_time_s == pytest.approx(best, rel=1e-6)
    assert set(plan.patch_order) == set(patches)


def test_second_step_on_the_joint_gtsp_poses_costs_no_more_and_more_samples_never_cost_more(chair):
    # Fig. 4.5 on a fixed pose sequence is exact: on the Joint-GTSP's own poses and samples it can only match or
    # undercut the joints the GTSP chose, and adding samples to every layer can only lower it further.
    scenario, arm, graph, _ = chair
    small = small_component(graph, 12)
    few = patch_ik_samples(small, arm, 2, np.random.default_rng(1), small.components[0])
    more = patch_ik_samples(small, arm, 12, np.random.default_rng(1), small.components[0])
    both = {p: np.vstack([few[p], more[p]]) for p in few}
    plan = plan_on(scenario, small, arm, "joint_gtsp", few, cost_function="effort", ik_samples=2)
    (path,) = plan.surface_paths
    def total(joints):
        return effort(joints[:-1], joints[1:], arm.limits.continuous).sum()
    def cost(a, b):
        return effort(a, b, arm.limits.continuous)
    on_few = joints_along_poses(small, arm, path.poses, few, cost)
    on_both = joints_along_poses(small, arm, path.poses, both, cost)
    assert total(path.joints) == pytest.approx(plan.figures.surface_effort_rad)
    assert total(on_few) <= total(path.joints) + 1e-9
    assert total(on_both) <= total(on_few) + 1e-9
    for (patch, direction), q in zip(path.poses, on_both):   # every row still puts the sponge on its pose
        assert np.abs(arm.forward(q) - small.tool_pose(patch, direction)).max() < 2e-3


def test_hierarchical_joint_gtsp_keeps_the_first_steps_poses_and_its_second_step_lowers_the_cost(chair):
    scenario, arm, graph, _ = chair
    small = small_component(graph, 12)
    patches = small.components[0]
    first = patch_ik_samples(small, arm, 1, np.random.default_rng(4), patches)   # as the planner samples them
    more = patch_ik_samples(small, arm, 9, np.random.default_rng(4), patches)
    union = {p: np.vstack([first[p], more[p]]) for p in first}
    joint = plan_on(scenario, small, arm, "joint_gtsp", first, cost_function="effort", ik_samples=1, seed=4)
    hierarchical = plan_on(scenario, small, arm, "hierarchical_joint_gtsp", union, cost_function="effort",
                           ik_samples=10, seed=4, first_step_ik_samples=1)
    (joint_path,), (path,) = joint.surface_paths, hierarchical.surface_paths
    assert [p for p, _ in path.poses] == [p for p, _ in joint_path.poses]
    assert np.allclose([d for _, d in path.poses], [d for _, d in joint_path.poses])
    # Its layers hold the first step's samples, so the second step can only match or undercut the Joint-GTSP(1).
    assert hierarchical.figures.surface_effort_rad <= joint.figures.surface_effort_rad + 1e-9
    for (patch, direction), q in zip(path.poses, path.joints):
        assert np.abs(arm.forward(q) - small.tool_pose(patch, direction)).max() < 2e-3
    with pytest.raises(CoveragePlanningError, match="first_step_ik_samples"):
        PlannerOptions(method="hierarchical_joint_gtsp", first_step_ik_samples=0)


@pytest.mark.parametrize("method", ["curvature_gtsp", "joint_gtsp", "hierarchical_joint_gtsp"])
def test_in_every_gtsp_plan_each_rows_heading_points_along_the_move_to_the_next_row(chair, method):
    # Issue 16: the sponge travels where it points (ch. 4 intro, Sec. 4.1.3, 4.2). Measured in the row's tangent
    # plane; before the heading rule the rows were 70-90 degrees off their move on average.
    scenario, arm, graph, _ = chair
    small = small_component(graph, 20)
    plan = plan_on(scenario, small, arm, method, ik_samples=2, first_step_ik_samples=1)
    (path,) = plan.surface_paths
    centres, normals = small.patches.centres, small.patches.normals
    moves = 0
    for (patch, direction), (following, _) in zip(path.poses, path.poses[1:]):
        heading = small.tool_pose(patch, direction)[:3, 0]
        move = centres[following] - centres[patch]
        move -= (move @ normals[patch]) * normals[patch]
        assert np.degrees(np.arccos(np.clip(heading @ move / np.linalg.norm(move), -1, 1))) < 1e-3
        moves += 1
    assert moves >= len(small.components[0]) - 1
    assert heading_travel_angles_deg(small, path.poses) == pytest.approx(np.zeros(moves), abs=1e-3)
    # The measure sees a heading that does not follow the path: every row at its patch's reference tangent.
    fixed = [(patch, small.reference_tangents[patch]) for patch, _ in path.poses]
    assert heading_travel_angles_deg(small, fixed).mean() > 20


def test_the_joint_gtsp_with_more_samples_costs_no_more_than_the_hierarchical_plan_it_starts_from(chair):
    scenario, arm, graph, _ = chair
    small = small_component(graph, 20)
    samples = patch_ik_samples(small, arm, 3, np.random.default_rng(0), small.components[0])
    joint = plan_on(scenario, small, arm, "joint_gtsp", samples, ik_samples=3, first_step_ik_samples=1)
    hierarchical = plan_on(scenario, small, arm, "hierarchical_joint_gtsp", samples, ik_samples=3,
                           first_step_ik_samples=1)
    assert joint.figures.surface_task_time_s <= hierarchical.figures.surface_task_time_s + 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_plans_cover_the_component_with_joints_that_reach_the_poses_within_velocity_limits(chair, method):
    scenario, arm, graph, _ = chair
    small = small_component(graph, 12)
    plan = plan_on(scenario, small, arm, method, cost_function="effort", ik_samples=2, seed=2)
    assert set(plan.patch_order) == set(int(p) for p in small.components[0])
    assert plan.joint_positions.shape == (len(plan.tool_poses), 7) == (len(plan.row_patch), 7)
    for q, pose in zip(plan.joint_positions, plan.tool_poses):
        assert np.abs(arm.forward(q) - pose).max() < 2e-3
    step = np.diff(plan.times_s)
    assert plan.times_s[0] == 0 and (step > 0).all()
    speed = np.abs(np.diff(plan.joint_positions, axis=0)) / step[:, None]
    assert (speed <= arm.limits.velocity_rad_s * (1 + 1e-9)).all()
    # Consecutive patches along the path are joined by collision-checked edges: shortcuts were expanded.
    adjacency = small.adjacency()
    assert all(adjacency[a, b] or a == b for a, b in zip(plan.patch_order, plan.patch_order[1:]))
    figures = plan.figures
    assert figures.effort_rad == pytest.approx(effort(plan.joint_positions[:-1], plan.joint_positions[1:],
                                                      arm.limits.continuous).sum())
    assert figures.planned_patch_count == 12 and figures.reachable_patch_count <= figures.patch_count


@pytest.fixture(scope="module")
def one_sample_plans(chair):
    """The chair's plan of every method over one IK sample per patch (the same samples for all), planned once for
    the tests that compare or measure them."""
    scenario, arm, graph, _ = chair
    samples = patch_ik_samples(graph, arm, 1, np.random.default_rng(0), np.concatenate(graph.components))
    return {method: plan_on(scenario, graph, arm, method, samples, ik_samples=1) for method in METHODS}


def test_gtsp_plans_need_less_task_time_than_the_euclidean_tsp_on_the_chair(one_sample_plans):
    figures = {method: plan.figures for method, plan in one_sample_plans.items()}
    # Distance as in the thesis's tables: the path over the patch centres; times over the whole executed motion.
    assert figures["euclidean_tsp"].surface_distance_m < figures["curvature_gtsp"].surface_distance_m
    assert figures["joint_gtsp"].task_time_s < figures["euclidean_tsp"].task_time_s
    assert figures["curvature_gtsp"].task_time_s < figures["euclidean_tsp"].task_time_s
    assert figures["hierarchical_joint_gtsp"].task_time_s < figures["euclidean_tsp"].task_time_s


def test_surface_figures_of_every_method_are_measured_over_every_component(chair, one_sample_plans):
    _, arm, graph, _ = chair
    for method, plan in one_sample_plans.items():
        planned = [{p for p, _ in path.poses} for path in plan.surface_paths]
        assert planned == [set(int(p) for p in component) for component in graph.components], method
        continuous = arm.limits.continuous
        for figure, velocity in ((plan.figures.surface_task_time_s, np.full(7, 2.0)),   # Sec. 4.4's omega
                                 (plan.figures.surface_task_time_urdf_s, arm.limits.velocity_rad_s)):
            assert figure == pytest.approx(sum(task_time(path.joints[:-1], path.joints[1:], velocity,
                                                         continuous).sum() for path in plan.surface_paths))
        # The executed motion visits no patch outside the plan, and the calculation leaves the motion out.
        assert set(plan.patch_order) <= set(int(p) for p in np.concatenate(graph.components))
        assert plan.figures.calculation_time_s > 0 and plan.figures.motion_time_s > 0


@pytest.fixture(scope="module")
def seed_two_graph(chair):
    """The chair's graph, scene and one IK sample per patch at seed 2 (see the test below)."""
    scenario, arm, _, cloud = chair
    graph, scene = cloud_graph(cloud, scenario, arm, 2)
    return graph, scene, patch_ik_samples(graph, arm, 1, np.random.default_rng(2), np.concatenate(graph.components))


@pytest.mark.parametrize("method", ["curvature_gtsp", "joint_gtsp"])
def test_no_executed_pose_collides_where_no_fallback_frees_a_leg(chair, seed_two_graph, method):
    # Seed 2's chair has a leg (on the backrest, by the seat) that neither sliding, lifting nor flipping makes free:
    # the motion stops before it and reaches the rest of the path by a transfer (it ran 93 poses into the chair).
    # Without the transfers through a home (hovering above the chair) the motion then stuck after a tap on a leg
    # under the seat and executed 93 of the 158 reachable patches.
    scenario, arm, _, _ = chair
    graph, scene, samples = seed_two_graph
    plan = plan_on_graph(graph, arm, PlannerOptions(method=method, ik_samples=1, seed=2), scene=scene,
                         home_configuration=scenario.pr2.arm_start, patch_samples=samples)
    assert plan.figures.colliding_pose_count == 0 and plan.figures.checked_pose_count > len(plan.joint_positions)
    assert plan.figures.planned_patch_count >= 0.8 * plan.figures.reachable_patch_count


def test_plan_coverage_runs_from_a_cloud_and_reports_every_stage(chair):
    scenario, _, _, cloud = chair
    stages = []
    plan = plan_coverage(cloud, PlannerOptions(method="euclidean_tsp", ik_samples=1), scenario,
                         progress=lambda stage, fraction: stages.append(stage))
    assert plan.figures.planned_patch_count > 1 and plan.joint_names[0].startswith("r_")
    assert [s for i, s in enumerate(stages) if s not in stages[:i]] == \
        ["patches", "graph", "inverse_kinematics", "solving", "trajectory"]


@pytest.mark.parametrize("cloud, message", [
    (np.empty((0, 3)), "empty"), (np.array([[1.0, 0.0, 0.5]]), "single"),
    (np.full((20, 3), np.nan), "NaN"), (np.random.default_rng(0).uniform(-1, 1, (30, 3)), "no valid patch")])
def test_bad_clouds_raise_a_clear_error(chair, cloud, message):
    with pytest.raises(CoveragePlanningError, match=message):
        plan_coverage(cloud, PlannerOptions(method="euclidean_tsp"), chair[0])


def test_unreachable_object_and_unknown_requests_raise_a_clear_error(chair):
    scenario, _, _, cloud = chair
    far = cloud + np.array([5.0, 5.0, 0.0])
    with pytest.raises(CoveragePlanningError, match="reachable"):
        plan_coverage(far, PlannerOptions(method="euclidean_tsp"), scenario)


@pytest.mark.parametrize("options, message", [
    ({"method": "dijkstra"}, "unknown method 'dijkstra' (known: euclidean_tsp, joint_gtsp, curvature_gtsp, "),
    ({"method": "joint_gtsp", "cost_function": "energy"}, "unknown cost function 'energy'"),
    ({"method": "joint_gtsp", "ik_samples": 0}, "ik_samples must be a whole number of at least 1"),
    ({"method": "joint_gtsp", "ik_samples": 2.5}, "ik_samples must be a whole number"),
    ({"method": "joint_gtsp", "seed": -1}, "seed must be a whole number of at least 0"),
    ({"method": "joint_gtsp", "gtsp_restarts": 0}, "gtsp_restarts must be a whole number of at least 1"),
    ({"method": "joint_gtsp", "time_limit_s": 0.0}, "time_limit_s must be positive"),
    ({"method": "joint_gtsp", "gtsp_backend": "concorde"}, "unknown GTSP backend 'concorde'"),
    ({"method": "curvature_gtsp", "beta": 1.0}, "beta must lie in (0, 1)"),
    ({"method": "joint_gtsp", "joint_speed_rad_s": 0.0}, "joint_speed_rad_s must be a positive number"),
    ({"method": "joint_gtsp", "joint_speed_rad_s": float("nan")}, "joint_speed_rad_s must be a positive number"),
    ({"method": "joint_gtsp", "motion_parameters": {"check_step_rad": 0.01}}, "motion_parameters must be"),
])
def test_planner_options_say_what_is_wrong_when_made(options, message):
    with pytest.raises(CoveragePlanningError) as raised:
        PlannerOptions(**options)
    assert message in str(raised.value)


def test_every_method_of_the_table_is_a_valid_option_and_the_defaults_are_the_thesis_choices():
    assert list(METHODS) == ["euclidean_tsp", "joint_gtsp", "curvature_gtsp", "hierarchical_joint_gtsp"]
    for method in METHODS:
        options = PlannerOptions(method=method)
        assert (options.cost_function, options.ik_samples, options.beta) == ("task_time", 3, 0.9)
        assert options.joint_speed_rad_s == 2.0     # Sec. 4.4: "a maximum velocity of omega = 2 for each joint"
        assert options.motion_parameters == MotionParameters()


def test_a_plan_keeps_the_options_it_was_made_with_and_counts_its_checks_at_their_motion_steps(chair):
    # A coarser arm check than the default: the plan's own figures count the configurations at its steps.
    scenario, arm, graph, _ = chair
    small = small_component(graph, 6)
    coarse = MotionParameters(arm_check_step_rad=0.09)
    plan = plan_on(scenario, small, arm, "euclidean_tsp", ik_samples=1, motion_parameters=coarse)
    assert plan.options.motion_parameters == coarse and plan.method == "euclidean_tsp" and plan.ik_samples == 1
    continuous = arm.limits.continuous
    assert plan.figures.arm_checked_pose_count == len(densify_joint_path(plan.joint_positions, continuous, 0.09))
    assert plan.figures.checked_pose_count == len(densify_joint_path(plan.joint_positions, continuous,
                                                                     coarse.check_step_rad))
    targets = plan.touch_targets()
    assert len(targets.centres) == plan.figures.reachable_patch_count
    assert targets.planned.sum() == plan.figures.planned_patch_count == 6
    # The figures are the judge's verdict on the plan's own joints, as an execution of it is judged.
    scene = CollisionScene.from_scenario(scenario)
    judged = judge_executed_motion(plan.joint_positions, arm, SpongeSweep(arm, scene, plan.graph_parameters),
                                   ArmCollision(arm, scene), plan.options.motion_parameters, targets)
    figures = plan.figures
    assert (judged.checked_pose_count, judged.colliding_pose_count, judged.arm_checked_pose_count,
            judged.arm_colliding_pose_count, judged.sponge_distance_m) == (
        figures.checked_pose_count, figures.colliding_pose_count, figures.arm_checked_pose_count,
        figures.arm_colliding_pose_count, figures.euclidean_distance_m)
    assert judged.planned_touched_count == 6
