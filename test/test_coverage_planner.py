"""The coverage_planner node over its action: Curvature-GTSP plans of the chair and the toy car, asked for by name
and scanned by the simulator's head camera (/sim/scan_object), executed on the simulator's PR2 touch the reachable
patches without the sponge or an arm link running into anything; a goal by name without a scan service gets a
clear answer (the other bad goals, cancels and SIGINT: test_coverage_planner_hostile)."""
import re

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from cleanbot_coverage.arm_collision import ARM_LINK_PREFIXES
from cleanbot_coverage.arm_kinematics import Pr2RightArm, wrapped_difference
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.convert import trajectory_arrays
from cleanbot_coverage.euclidean_graph import GraphParameters, build_euclidean_graph
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.surface_patches import surface_patches
from cleanbot_coverage.touch import densify_joint_path, sponge_face_poses, touched_patches
from cleanbot_models.scenario import load_scenario
from cleanbot_msgs.action import PlanCoverage
from cleanbot_msgs.srv import ScanObject
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.manipulation import ManipulationSimulation
from cleanbot_tools.actions import RaceFreeActionClient
from cleanbot_tools.point_clouds import cloud_to_points
from helpers import CONFIG, plan_coverage_goal, start_coverage_planner


def _start_sim(ros_graph, **params):
    """The simulator with the PR2 among the objects: the head camera's /sim/scan_object serves the goals by name."""
    return ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                                params={"scenario": "objects", **params})


@pytest.mark.parametrize("object_name", ["chair", "toy_car"])
def test_curvature_gtsp_plan_executed_on_the_pr2_touches_95_percent_of_the_reachable_patches(ros_graph, object_name):
    # /joint_states as dense as the plan's 1 cm rows (400 Hz): the touches and collisions are judged on the
    # states between which the motion is taken as straight in joint space, and at the default 50 Hz one state
    # spans about seven rows, whose chord cuts into the chair where the sponge turns.
    sim_process = _start_sim(ros_graph, real_time_factor=1.0, rate_hz=400.0, joint_states_rate_hz=400.0)
    planner = start_coverage_planner(ros_graph, execute=True, use_sim_time=True)
    node = ros_graph.context.node("coverage_probe")
    states, feedback = [], []
    node.create_subscription(JointState, "/joint_states", states.append, 20000)
    client = RaceFreeActionClient(node, PlanCoverage, "/plan_coverage")
    ros_graph.wait_for(lambda: states, 60, "joint states of the PR2")

    goal = PlanCoverage.Goal(object_name=object_name, method="curvature_gtsp", cost_function="task_time", ik_samples=3)
    result = plan_coverage_goal(ros_graph, client, goal, 600, feedback)
    assert result.success, result.message
    assert f"'{object_name}' as /sim/scan_object saw it (" in result.message, result.message
    assert {f.feedback.stage for f in feedback} >= {"patches", "graph", "solving", "execution"}
    figures = result.figures
    assert 0 < figures.reachable_patch_count <= figures.patch_count and figures.task_time_s > 0
    # The executed motion runs at the URDF limits: it takes longer than the surface path timed there (it adds the
    # dense legs and transfers); the table figure is timed at the thesis's 2 rad/s, below every PR2 arm limit
    # (2.08-3.6 rad/s).
    assert figures.colliding_pose_count == 0 and 0 < figures.surface_task_time_urdf_s < figures.task_time_s
    assert figures.surface_task_time_s > figures.surface_task_time_urdf_s

    # The node's own count of the touched planned patches, and its collision verdict.
    touched = re.search(r"(\d+) of (\d+) reachable", result.message)
    assert touched, result.message
    # Every state heard, to the plan's end: lost states leave chords that miss patches and cut into the object.
    assert "gaps in the joint states" not in result.message and "had not reached" not in result.message, \
        result.message
    assert int(touched.group(2)) == figures.reachable_patch_count, result.message
    assert int(touched.group(1)) >= 0.95 * figures.reachable_patch_count, result.message
    assert "no collision of the sponge" in result.message, result.message
    assert "no collision of the arm's links" in result.message, result.message

    # The same, measured here from the joint states the simulator published: every planned sponge pose sits on its
    # patch's centre, with z into the surface.
    scenario = load_scenario("objects", [CONFIG / "scenarios"])
    arm = Pr2RightArm(scenario.pr2.base_xy_yaw, scenario.pr2.torso_m)
    names, _, planned_q = trajectory_arrays(result.joint_trajectory)
    assert names == list(arm.joint_names)

    def arm_positions(state):
        return [state.position[list(state.name).index(n)] for n in names]
    # The result can come before this probe has heard the last states (a loaded machine): wait for the arm's end.
    ros_graph.wait_for(lambda: np.abs(wrapped_difference(arm_positions(states[-1]), planned_q[-1])).max() < 1e-3, 60,
                       "the probe to hear the arm at the plan's last configuration (the arm did not finish the plan)")
    recorded = np.array([arm_positions(s) for s in states])
    arrived = np.flatnonzero(np.abs(wrapped_difference(recorded, planned_q[0])).max(axis=1) < 0.05)
    assert len(arrived), "the arm never reached the plan's first configuration"
    executed = recorded[arrived[0]:]
    assert np.abs(wrapped_difference(executed[-1], planned_q[-1])).max() < 1e-3, "the arm did not finish the plan"
    faces = sponge_face_poses(arm, densify_joint_path(executed, arm.limits.continuous, 0.01))
    # The reachable patches, rebuilt as the node built them (the cloud the simulator's head camera gave it, seed 0
    # for the set cover and the IK).
    scan = ros_graph.context.call(node, ScanObject, "/sim/scan_object", ScanObject.Request(object_name=object_name))
    assert scan.success and scan.cloud.header.frame_id == "map", scan.message
    # The checks below take a minute of CPU: the 400 Hz simulator and the planner need none of it any more.
    assert planner.stop() == 0 and sim_process.stop() == 0
    viewpoint = arm.head_camera_position(scenario.pr2.head_pan_tilt)
    rng = np.random.default_rng(0)
    patches = surface_patches(cloud_to_points(scan.cloud), viewpoint, rng=rng)
    graph = build_euclidean_graph(patches, arm, CollisionScene.from_scenario(scenario), rng=rng)
    reachable = np.flatnonzero(graph.reachable)
    assert len(reachable) == figures.reachable_patch_count
    report = touched_patches(faces, patches.centres[reachable], patches.normals[reachable])
    assert report.touched_fraction >= 0.95, f"{report.touched_count} of {len(reachable)} reachable patches touched"
    sweep = SpongeSweep(arm, CollisionScene.from_scenario(scenario), GraphParameters())
    hits = {name for face in faces for name in sweep.pose_collides(face)}
    assert not hits, f"the executed sponge ran into {sorted(hits)}"
    # The arm's links, judged by pybullet on the simulator's own PR2 meshes (the planner checks them with coal).
    sim = ManipulationSimulation(scenario)
    client, robot = sim.world.client, sim.pr2.body
    links = [j for j in range(p.getNumJoints(robot, physicsClientId=client))
             if p.getJointInfo(robot, j, physicsClientId=client)[12].decode().startswith(ARM_LINK_PREFIXES)]
    bodies = [b for b in range(p.getNumBodies(physicsClientId=client)) if b != robot]
    touching = 0
    for q in densify_joint_path(executed, arm.limits.continuous, 0.03)[::2]:
        sim.pr2.set_arm(q)
        touching += any(p.getClosestPoints(robot, body, 0.0, linkIndexA=link, physicsClientId=client)
                        for link in links for body in _bodies_near(client, robot, link, bodies))
    sim.close()
    assert touching == 0, f"an arm link touched the scene at {touching} executed configurations"


def test_a_goal_by_name_without_a_scan_service_fails_clearly_and_the_node_keeps_serving(ros_graph):
    planner = start_coverage_planner(ros_graph, object_scan_service="/nowhere/scan_object", object_scan_timeout_s=1.0)
    node = ros_graph.context.node("coverage_probe")
    client = RaceFreeActionClient(node, PlanCoverage, "/plan_coverage")
    for _ in range(2):
        result = plan_coverage_goal(ros_graph, client, PlanCoverage.Goal(object_name="chair"), 60)
        assert not result.success
        assert "no /nowhere/scan_object service answered within 1 s to scan 'chair'" in result.message, result.message
        assert planner.is_running()
    empty = plan_coverage_goal(ros_graph, client, PlanCoverage.Goal(), 60)
    assert "cloud is empty and it names no object_name" in empty.message


def _bodies_near(client: int, robot: int, link: int, bodies: list[int]) -> set[int]:
    """The bodies whose bounding boxes overlap the link's: pybullet's broad phase, so that the exact closest-point
    query runs only where contact is possible (a link at distance 0 from a body overlaps its box)."""
    low, high = p.getAABB(robot, link, physicsClientId=client)
    overlapping = p.getOverlappingObjects(low, high, physicsClientId=client) or []
    return {body for body, _ in overlapping if body in bodies}
