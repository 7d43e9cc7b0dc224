"""The coverage planners (Sec. 4.1.3, 4.2, 4.3) on the simulator's chair, and against brute force on small cases."""
import dataclasses
import itertools

import numpy as np
import pytest
from scipy.sparse.csgraph import floyd_warshall

from cleanbot_coverage.coverage_plan import (METHODS, CoveragePlanningError, EdgeEndPoses, arm_for_scenario,
                                             default_scenario, joints_along_poses, layered_shortest_path,
                                             object_graph, plan_coverage, plan_on_graph)
from cleanbot_coverage.euclidean_graph import (CollisionScene, build_euclidean_graph, patch_ik_samples,
                                               sample_object_cloud)
from cleanbot_coverage.joint_costs import effort, task_time
from cleanbot_coverage.surface_patches import surface_patches


@pytest.fixture(scope="module")
def chair():
    scenario = default_scenario()
    arm = arm_for_scenario(scenario)
    viewpoint = arm.head_camera_position(scenario.pr2.head_pan_tilt)
    cloud = sample_object_cloud(scenario, "chair", viewpoint, 0.01, 0.0, np.random.default_rng(0))
    patches = surface_patches(cloud, viewpoint, rng=np.random.default_rng(0))
    graph = build_euclidean_graph(patches, arm, CollisionScene.from_scenario(scenario), rng=np.random.default_rng(0))
    return scenario, arm, graph, cloud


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
    _, arm, graph, _ = chair
    small = small_component(graph, 4)
    samples = patch_ik_samples(small, arm, 2, np.random.default_rng(1), small.components[0])
    plan = plan_on_graph(small, arm, method="joint_gtsp", cost_function="task_time", ik_samples=2,
                         patch_samples=samples)
    # Brute force: the same nodes (edge-end poses x IK samples), Eq. 4.4 costs completed by Floyd-Warshall, every
    # order of the patches and every choice of one node per patch.
    nodes = EdgeEndPoses.of(small, small.components[0])
    configuration, patch_of = [], []
    for k, patch in enumerate(nodes.patch):
        turned = arm.rotate_about_tool_z(samples[int(patch)], small.yaw_of(int(patch), nodes.direction[k]))
        configuration += list(turned)
        patch_of += [int(patch)] * len(turned)
    configuration, patch_of = np.array(configuration), np.array(patch_of)
    adjacency = small.adjacency()
    costs = task_time(configuration[:, None], configuration[None, :], arm.limits.velocity_rad_s,
                      arm.limits.continuous)
    costs[~adjacency[np.ix_(patch_of, patch_of)]] = np.inf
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
    _, arm, graph, _ = chair
    small = small_component(graph, 12)
    few = patch_ik_samples(small, arm, 2, np.random.default_rng(1), small.components[0])
    more = patch_ik_samples(small, arm, 12, np.random.default_rng(1), small.components[0])
    both = {p: np.vstack([few[p], more[p]]) for p in few}
    plan = plan_on_graph(small, arm, method="joint_gtsp", cost_function="effort", ik_samples=2, patch_samples=few)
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
    _, arm, graph, _ = chair
    small = small_component(graph, 12)
    patches = small.components[0]
    first = patch_ik_samples(small, arm, 1, np.random.default_rng(4), patches)   # as the planner samples them
    more = patch_ik_samples(small, arm, 9, np.random.default_rng(4), patches)
    union = {p: np.vstack([first[p], more[p]]) for p in first}
    joint = plan_on_graph(small, arm, method="joint_gtsp", cost_function="effort", ik_samples=1, seed=4,
                          patch_samples=first)
    hierarchical = plan_on_graph(small, arm, method="hierarchical_joint_gtsp", cost_function="effort",
                                 ik_samples=10, seed=4, patch_samples=union, first_step_ik_samples=1)
    (joint_path,), (path,) = joint.surface_paths, hierarchical.surface_paths
    assert [p for p, _ in path.poses] == [p for p, _ in joint_path.poses]
    assert np.allclose([d for _, d in path.poses], [d for _, d in joint_path.poses])
    # Its layers hold the first step's samples, so the second step can only match or undercut the Joint-GTSP(1).
    assert hierarchical.figures.surface_effort_rad <= joint.figures.surface_effort_rad + 1e-9
    for (patch, direction), q in zip(path.poses, path.joints):
        assert np.abs(arm.forward(q) - small.tool_pose(patch, direction)).max() < 2e-3
    with pytest.raises(CoveragePlanningError, match="first_step_ik_samples"):
        plan_on_graph(small, arm, method="hierarchical_joint_gtsp", first_step_ik_samples=0)


@pytest.mark.parametrize("method", METHODS)
def test_plans_cover_the_component_with_joints_that_reach_the_poses_within_velocity_limits(chair, method):
    _, arm, graph, _ = chair
    small = small_component(graph, 12)
    plan = plan_on_graph(small, arm, method=method, cost_function="effort", ik_samples=2, seed=2)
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


def test_gtsp_plans_need_less_task_time_than_the_euclidean_tsp_on_the_chair(chair):
    _, arm, graph, _ = chair
    samples = patch_ik_samples(graph, arm, 1, np.random.default_rng(0), graph.components[0])
    figures = {method: plan_on_graph(graph, arm, method=method, ik_samples=1, patch_samples=samples).figures
               for method in METHODS}
    # Distance as in the thesis's tables: the path over the patch centres; times over the whole executed motion.
    assert figures["euclidean_tsp"].surface_distance_m < figures["curvature_gtsp"].surface_distance_m
    assert figures["joint_gtsp"].task_time_s < figures["euclidean_tsp"].task_time_s
    assert figures["curvature_gtsp"].task_time_s < figures["euclidean_tsp"].task_time_s
    assert figures["hierarchical_joint_gtsp"].task_time_s < figures["euclidean_tsp"].task_time_s


def test_surface_figures_of_every_method_are_measured_over_every_component(chair):
    _, arm, graph, _ = chair
    samples = patch_ik_samples(graph, arm, 1, np.random.default_rng(0), np.concatenate(graph.components))
    for method in METHODS:
        plan = plan_on_graph(graph, arm, method=method, ik_samples=1, patch_samples=samples)
        planned = [{p for p, _ in path.poses} for path in plan.surface_paths]
        assert planned == [set(int(p) for p in component) for component in graph.components], method
        velocity, continuous = arm.limits.velocity_rad_s, arm.limits.continuous
        assert plan.figures.surface_task_time_s == pytest.approx(sum(
            task_time(path.joints[:-1], path.joints[1:], velocity, continuous).sum() for path in plan.surface_paths))
        # The executed motion visits no patch outside the plan, and the calculation leaves the motion out.
        assert set(plan.patch_order) <= set(int(p) for p in np.concatenate(graph.components))
        assert plan.figures.calculation_time_s > 0 and plan.figures.motion_time_s > 0


@pytest.mark.parametrize("method", ["curvature_gtsp", "joint_gtsp"])
def test_no_executed_pose_collides_where_no_fallback_frees_a_leg(chair, method):
    # Seed 2's chair has a leg (on the backrest, by the seat) that neither sliding, lifting nor flipping makes free:
    # the motion stops before it and reaches the rest of the path by a transfer (it ran 93 poses into the chair).
    # Without the transfers through a home (hovering above the chair) the motion then stuck after a tap on a leg
    # under the seat and executed 93 of the 158 reachable patches.
    scenario, arm, _, _ = chair
    graph, scene = object_graph(scenario, arm, "chair", 2)
    samples = patch_ik_samples(graph, arm, 1, np.random.default_rng(2), np.concatenate(graph.components))
    plan = plan_on_graph(graph, arm, method=method, ik_samples=1, seed=2, patch_samples=samples, scene=scene)
    assert plan.figures.colliding_pose_count == 0 and plan.figures.checked_pose_count > len(plan.joint_positions)
    assert plan.figures.planned_patch_count >= 0.8 * plan.figures.reachable_patch_count


def test_plan_coverage_runs_from_a_cloud_and_reports_every_stage(chair):
    scenario, _, _, cloud = chair
    stages = []
    plan = plan_coverage(cloud, method="euclidean_tsp", ik_samples=1, scenario=scenario,
                         progress=lambda stage, fraction: stages.append(stage))
    assert plan.figures.planned_patch_count > 1 and plan.joint_names[0].startswith("r_")
    assert [s for i, s in enumerate(stages) if s not in stages[:i]] == \
        ["patches", "graph", "inverse_kinematics", "solving", "trajectory"]


@pytest.mark.parametrize("cloud, message", [
    (np.empty((0, 3)), "empty"), (np.array([[1.0, 0.0, 0.5]]), "single"),
    (np.full((20, 3), np.nan), "NaN"), (np.random.default_rng(0).uniform(-1, 1, (30, 3)), "no valid patch")])
def test_bad_clouds_raise_a_clear_error(chair, cloud, message):
    with pytest.raises(CoveragePlanningError, match=message):
        plan_coverage(cloud, method="euclidean_tsp", scenario=chair[0])


def test_unreachable_object_and_unknown_requests_raise_a_clear_error(chair):
    scenario, _, _, cloud = chair
    far = cloud + np.array([5.0, 5.0, 0.0])
    with pytest.raises(CoveragePlanningError, match="reachable"):
        plan_coverage(far, method="euclidean_tsp", scenario=scenario)
    with pytest.raises(CoveragePlanningError, match="unknown method"):
        plan_coverage(cloud, method="dijkstra", scenario=scenario)
    with pytest.raises(CoveragePlanningError, match="unknown cost function"):
        plan_coverage(cloud, method="joint_gtsp", cost_function="energy", scenario=scenario)
