"""The Euclidean graph (Sec. 4.1.2): reachability by IK, k nearest neighbours within r, swept-sponge collision
checks against object and scene, connected components."""
from pathlib import Path

import numpy as np
import pytest

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import IkSettings, Pr2RightArm
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.euclidean_graph import GraphParameters, build_euclidean_graph, candidate_edges, patch_ik_samples
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.surface_patches import SurfacePatches, surface_patches
from cleanbot_models.scenario import ObjectPart, load_scenario
from cleanbot_sim.object_scanner import sample_object_cloud

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("objects", [CONFIG])


@pytest.fixture(scope="module")
def arm(scenario):
    return Pr2RightArm(scenario.pr2.base_xy_yaw, scenario.pr2.torso_m)


@pytest.fixture(scope="module")
def viewpoint(scenario, arm):
    return arm.head_camera_position(scenario.pr2.head_pan_tilt)


@pytest.fixture(scope="module")
def chair_graph(scenario, arm, viewpoint):
    cloud = sample_object_cloud(scenario, "chair", viewpoint, spacing_m=0.015)
    patches = surface_patches(cloud, viewpoint, rng=np.random.default_rng(0))
    return build_euclidean_graph(patches, arm, CollisionScene.from_scenario(scenario), rng=np.random.default_rng(0))


def _row_of_patches(xs, y, z):
    """Patches on a horizontal surface at height z, one per x, normals up (SurfacePatches built by hand)."""
    centres = np.column_stack([xs, np.full(len(xs), y), np.full(len(xs), z)])
    count = len(xs)
    return SurfacePatches(points=centres, centres=centres, normals=np.tile([0.0, 0.0, 1.0], (count, 1)),
                          members=tuple(np.array([i]) for i in range(count)), seed_points=np.arange(count),
                          rmse_m=np.zeros(count), uncovered=np.empty(0, int), candidate_count=count,
                          dropped_nan_points=0, viewpoint=np.array([0.0, 0.0, 1.5]))


def test_a_box_between_two_patches_removes_their_edges_and_splits_the_graph(arm):
    # A tabletop at z = 0.55 in front of the robot with patches along x; a 4 cm wall stands across it at x = 0.56.
    patches = _row_of_patches(np.array([0.40, 0.45, 0.50, 0.62, 0.67]), -0.45, 0.55)
    table = ObjectPart("table", "box", (0.55, -0.45, 0.525), (0.5, 0.5, 0.05))
    wall = ObjectPart("wall", "box", (0.56, -0.45, 0.65), (0.02, 0.5, 0.2))
    # The sponge alone (the thesis's check): the arm's links are the next test's.
    parameters = GraphParameters(k=4, radius_m=0.3, check_arm_links=False)
    graph = build_euclidean_graph(patches, arm, CollisionScene([table, wall]), parameters, np.random.default_rng(0))
    assert graph.reachable.all()
    for i, j in graph.edges:
        assert (patches.centres[i, 0] < 0.56) == (patches.centres[j, 0] < 0.56)   # none crosses the wall
    assert any(patches.centres[i, 0] < 0.56 < patches.centres[j, 0] for i, j in graph.rejected_edges)
    assert sorted(map(sorted, (c.tolist() for c in graph.components))) == [[0, 1, 2], [3, 4]]
    # Without the wall the sponge slides over the tabletop everywhere: one component.
    open_graph = build_euclidean_graph(patches, arm, CollisionScene([table]), parameters, np.random.default_rng(0))
    assert len(open_graph.components) == 1 and len(open_graph.rejected_edges) == 0


def test_a_patch_the_sponge_cannot_rest_on_without_entering_another_part_is_not_reachable(arm):
    # A 4 cm high ridge on the tabletop from x = 0.55 to 0.57: a sponge (9 x 6 cm) centred 2 cm before it reaches
    # into it whichever way it lies; 10 cm before it, it does not.
    patches = _row_of_patches(np.array([0.45, 0.53]), -0.45, 0.55)
    table = ObjectPart("table", "box", (0.55, -0.45, 0.525), (0.5, 0.5, 0.05))
    ridge = ObjectPart("ridge", "box", (0.56, -0.45, 0.57), (0.02, 0.5, 0.04))
    parameters = GraphParameters(check_arm_links=False)
    graph = build_euclidean_graph(patches, arm, CollisionScene([table, ridge]), parameters, np.random.default_rng(0))
    assert graph.reachable.tolist() == [True, False]
    assert build_euclidean_graph(patches, arm, CollisionScene([table]), parameters,
                                 np.random.default_rng(0)).reachable.all()


def test_a_patch_is_reachable_only_with_the_arms_links_clear_of_the_scene(arm):
    # The same wall: with the sponge on the patches 6 cm in front of it or behind it, the gripper or the forearm
    # is in the wall for every solution of the self-motion the graph searches.
    patches = _row_of_patches(np.array([0.40, 0.45, 0.50, 0.62, 0.67]), -0.45, 0.55)
    table = ObjectPart("table", "box", (0.55, -0.45, 0.525), (0.5, 0.5, 0.05))
    wall = ObjectPart("wall", "box", (0.56, -0.45, 0.65), (0.02, 0.5, 0.2))
    scene = CollisionScene([table, wall])
    sponge_only = build_euclidean_graph(patches, arm, scene, GraphParameters(k=4, radius_m=0.3, check_arm_links=False),
                                        np.random.default_rng(0))
    checked = build_euclidean_graph(patches, arm, scene, GraphParameters(k=4, radius_m=0.3), np.random.default_rng(0))
    links = ArmCollision(arm, scene)
    assert sponge_only.reachable.all() and not checked.reachable.all() and checked.reachable[[0, 1, 4]].all()
    for patch in np.flatnonzero(~checked.reachable):
        assert any(hit.endswith("/wall") for hit in links.colliding_parts(sponge_only.joint_solutions[patch]))
    for patch in np.flatnonzero(checked.reachable):
        assert links.colliding_parts(checked.joint_solutions[patch]) == []
    # Without the wall nothing is in the way.
    assert build_euclidean_graph(patches, arm, CollisionScene([table]), GraphParameters(k=4, radius_m=0.3),
                                 np.random.default_rng(0)).reachable.all()


def test_a_sponge_pressed_into_the_surface_collides_and_one_resting_on_it_does_not(arm):
    table = ObjectPart("table", "box", (0.55, -0.45, 0.525), (0.5, 0.5, 0.05))
    sweep = SpongeSweep(arm, CollisionScene([table]), GraphParameters())
    up = np.array([0.0, 0.0, 1.0])
    assert not sweep.collides([0.5, -0.45, 0.55], up, [0.6, -0.45, 0.55], up)
    assert sweep.collides([0.5, -0.45, 0.54], up, [0.6, -0.45, 0.54], up)   # 1 cm into the table top
    assert sweep.collides([0.5, -0.45, 0.55], up, [0.6, -0.45, 0.55], -up)  # a plate's two sides: no straight move


def test_chair_graph_edges_are_short_collision_free_and_join_reachable_patches(chair_graph, arm, scenario):
    graph, parameters = chair_graph, chair_graph.parameters
    assert 0 < graph.reachable.sum() < len(graph.reachable)   # the far side of the chair is out of reach
    assert np.all(graph.reachable[graph.edges])
    assert np.all(graph.edge_lengths_m <= parameters.radius_m + 1e-12)
    assert len(graph.edges) > graph.reachable.sum()
    # Every kept edge re-checked with a five times finer sweep still touches nothing.
    fine = SpongeSweep(arm, CollisionScene.from_scenario(scenario),
                       GraphParameters(sweep_step_m=0.001, sweep_step_rad=np.radians(1)))
    centres, normals = graph.patches.centres, graph.patches.normals
    assert not any(fine.collides(centres[i], normals[i], centres[j], normals[j]) for i, j in graph.edges)
    # The components partition the reachable patches, and no edge joins two components.
    members = np.concatenate(graph.components)
    assert sorted(members.tolist()) == np.flatnonzero(graph.reachable).tolist()
    label = {int(node): c for c, component in enumerate(graph.components) for node in component}
    assert all(label[i] == label[j] for i, j in graph.edges)
    assert [len(c) for c in graph.components] == sorted((len(c) for c in graph.components), reverse=True)


def test_joint_solutions_reach_their_patches_in_every_travel_direction(chair_graph, arm):
    graph = chair_graph
    assert np.isnan(graph.joint_solutions[~graph.reachable]).all()
    for i, j in graph.edges[:20]:
        travel = graph.patches.centres[j] - graph.patches.centres[i]
        for patch in (i, j):
            q = graph.solution_for(arm, patch, travel)
            position, rotation = arm.pose_error(q, graph.tool_pose(patch, travel))
            assert position < 1e-3 and rotation < 0.01 and arm.limits.within(q)


def test_null_space_samples_per_patch_turn_to_the_edge_directions(chair_graph, arm):
    graph = chair_graph
    i, j = graph.edges[0]
    samples = patch_ik_samples(graph, arm, 3, np.random.default_rng(0))
    assert set(samples) == set(np.flatnonzero(graph.reachable).tolist())
    assert len(samples[i]) == 3
    travel = graph.patches.centres[j] - graph.patches.centres[i]
    for q in graph.solution_for(arm, i, travel, samples[i]):
        position, rotation = arm.pose_error(q, graph.tool_pose(i, travel))
        assert position < 1e-3 and rotation < 0.01


def test_candidate_edges_are_the_k_nearest_within_the_radius():
    centres = np.column_stack([np.arange(10) * 0.03, np.zeros(10), np.zeros(10)])
    edges = candidate_edges(centres, np.arange(10), k=2, radius_m=0.1)
    # Each inner node's two nearest are its two neighbours; an end node's are the next two along the line.
    assert {tuple(e) for e in edges} == {(a, a + 1) for a in range(9)} | {(0, 2), (7, 9)}
    assert len(candidate_edges(centres, np.arange(10), k=8, radius_m=0.02)) == 0   # all 3 cm apart
    assert candidate_edges(centres, np.array([4]), k=8, radius_m=0.1).shape == (0, 2)


def test_an_object_out_of_reach_gives_no_nodes(arm):
    patches = _row_of_patches(np.array([1.6, 1.65, 1.7]), 0.0, 0.5)
    fast = Pr2RightArm(settings=IkSettings(restarts=2))
    graph = build_euclidean_graph(patches, fast, CollisionScene([]), GraphParameters(ik_restarts=2))
    assert not graph.reachable.any() and graph.components == () and len(graph.edges) == 0


def test_bad_graph_parameters_are_rejected():
    with pytest.raises(ValueError, match="k must be at least 1"):
        GraphParameters(k=0)
    with pytest.raises(ValueError, match="must not be negative"):
        GraphParameters(tool_clearance_m=-0.001)
