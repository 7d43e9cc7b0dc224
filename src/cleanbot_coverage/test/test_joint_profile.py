"""Where a path's joint motion goes (thesis Fig. 4.4): the per-joint split adds up to the plan's own figures, the
sponge's rotation is measured between the planned poses, and the plot is written."""
import dataclasses

import numpy as np
import pytest

from cleanbot_coverage.arm_motion import ComponentPath
from cleanbot_coverage.coverage_plan import PlannerOptions, arm_for_scenario, cloud_graph, plan_on_graph
from cleanbot_coverage.joint_profile import joint_profile
from cleanbot_coverage.plots import plot_joint_displacement
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, find_scenario
from cleanbot_sim.object_scanner import sample_object_cloud


@pytest.fixture(scope="module")
def chair_piece():
    scenario = find_scenario(DEFAULT_PR2_SCENARIO)
    arm = arm_for_scenario(scenario)
    cloud = sample_object_cloud(scenario, "chair", arm.head_camera_position(scenario.pr2.head_pan_tilt))
    graph, scene = cloud_graph(cloud, scenario, arm, 0)
    # The largest component alone keeps the test short; its figures are those of one path.
    graph = dataclasses.replace(graph, components=graph.components[:1])
    return arm, graph, scene, scenario.pr2.arm_start


@pytest.mark.parametrize("method", ["euclidean_tsp", "curvature_gtsp"])
def test_the_joints_split_the_plans_effort_and_task_time(chair_piece, method):
    arm, graph, scene, home = chair_piece
    plan = plan_on_graph(graph, arm, PlannerOptions(method=method, cost_function="effort", ik_samples=1), scene=scene,
                         home_configuration=home)
    profile = joint_profile(graph, arm, plan.surface_paths, plan.options.task_time_velocities(arm))
    assert len(profile.leg_time_s) == len(plan.surface_paths[0].poses) - 1
    assert profile.effort_by_joint().sum() == pytest.approx(plan.figures.surface_effort_rad)
    assert profile.time_by_joint().sum() == pytest.approx(plan.figures.surface_task_time_s)
    assert profile.distance_m.sum() == pytest.approx(plan.figures.surface_distance_m)
    curves = profile.cumulative_displacement()
    assert (curves[0] == 0).all() and curves[-1] == pytest.approx(profile.effort_by_joint())
    assert (np.diff(curves, axis=0) >= 0).all()
    # Fig. 4.4's observation: along the TSP path the wrist roll does most of the work, turning with the sponge.
    if method == "euclidean_tsp":
        wrist_roll = profile.joint("r_wrist_roll_joint")
        assert np.argmax(profile.effort_by_joint()) == wrist_roll
        assert 0.8 < profile.wrist_roll_per_sponge_rotation < 1.25


def test_turning_the_sponge_on_a_patch_moves_the_wrist_roll_by_the_same_angle(chair_piece):
    arm, graph, _, _ = chair_piece
    patch = int(graph.components[0][0])
    tangent, normal = graph.reference_tangents[patch], graph.patches.normals[patch]
    directions = [tangent, np.cross(normal, tangent)]   # a quarter turn about the normal
    joints = np.array([arm.rotate_about_tool_z(graph.joint_solutions[patch][None], graph.yaw_of(patch, d))[0]
                       for d in directions])
    profile = joint_profile(graph, arm, [ComponentPath([(patch, d) for d in directions], joints)])
    assert profile.sponge_rotation_rad == pytest.approx([np.pi / 2])
    assert profile.wrist_roll_per_sponge_rotation == pytest.approx(1.0)
    moved = profile.displacement_rad[0]
    assert moved[profile.joint("r_wrist_roll_joint")] == pytest.approx(np.pi / 2)
    assert np.delete(moved, profile.joint("r_wrist_roll_joint")) == pytest.approx(np.zeros(6), abs=1e-9)
    assert profile.distance_m == pytest.approx([0.0])


def test_a_single_patch_path_has_no_legs_and_the_plot_needs_a_profile(chair_piece, tmp_path):
    arm, graph, _, _ = chair_piece
    patch = int(graph.components[0][0])
    empty = joint_profile(graph, arm, [ComponentPath([(patch, graph.reference_tangents[patch])],
                                                     graph.joint_solutions[patch][None])])
    assert len(empty.leg_time_s) == 0 and empty.effort_by_joint().sum() == 0
    assert empty.wrist_roll_per_sponge_rotation == 1.0
    with pytest.raises(ValueError, match="no profile"):
        plot_joint_displacement(tmp_path / "none.png", {})


def test_the_joint_displacement_plot_is_a_png(chair_piece, tmp_path):
    arm, graph, scene, home = chair_piece
    plan = plan_on_graph(graph, arm, PlannerOptions(method="euclidean_tsp", ik_samples=1), scene=scene,
                         home_configuration=home)
    path = plot_joint_displacement(tmp_path / "profile.png", {"TSP": joint_profile(graph, arm, plan.surface_paths)},
                                   "chair")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    assert not list(tmp_path.glob(".*"))    # no temporary file left beside it
