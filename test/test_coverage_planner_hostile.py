"""coverage_planner under hostile goals (issue 13, item 16 and the hostile-input module): every bad goal ends with a
clear reason and the node serves the next good goal; a goal beyond the documented limits (max_cloud_points,
max_ik_samples, max_gtsp_nodes) is refused at once; a second goal while one is planned is rejected; a cancel during
solving ends the goal within a couple of seconds, and SIGINT stops the node as quickly."""
import signal
import time

import numpy as np
import pytest

from cleanbot_models.pr2 import head_camera_position
from cleanbot_models.scenario import find_scenario
from cleanbot_msgs.action import PlanCoverage
from cleanbot_sim.object_scanner import sample_object_cloud
from cleanbot_tools.actions import RaceFreeActionClient
from cleanbot_tools.point_clouds import points_to_cloud
from helpers import CONFIG, plan_coverage_goal, send_coverage_goal, start_coverage_planner

# The longest a cancel or SIGINT may take to end a goal (the planner checks every few hundred milliseconds; the
# issue asks for a second or two, and a loaded CI machine gets a little more).
STOP_BOUND_S = 3.0
# A SIGINT ends the process too: rclpy's shutdown and the interpreter's exit come on top of the goal's end (1-2 s on
# a quiet machine; 4.8 s measured with a two-process benchmark running beside the tests).
EXIT_BOUND_S = 8.0


def _toy_car_cloud() -> np.ndarray:
    """The toy car as the PR2's head camera sees it in the 'objects' scenario (what /sim/scan_object sends)."""
    scenario = find_scenario("objects")
    setup = scenario.pr2
    viewpoint = head_camera_position(setup.base_xy_yaw, setup.torso_m, setup.head_pan_tilt)
    return sample_object_cloud(scenario, "toy_car", viewpoint)


def _malformed(**fields):
    cloud = points_to_cloud(np.array([[0.6, -0.4, 0.55], [0.61, -0.4, 0.55], [0.6, -0.41, 0.55]]))
    for name, value in fields.items():
        setattr(cloud, name, value)
    return cloud


def test_bad_goals_end_with_a_clear_message_and_the_node_keeps_serving(ros_graph):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml", params={"scenario": "objects"})
    planner = start_coverage_planner(ros_graph, max_cloud_points=5000, max_gtsp_nodes=500)
    node = ros_graph.context.node("coverage_probe")
    client = RaceFreeActionClient(node, PlanCoverage, "/plan_coverage")
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(np.arange(0, 0.2, 0.01), np.arange(0, 0.2, 0.01)), -1).reshape(-1, 2)
    far_plane = np.column_stack([grid[:, 0] + 3.0, grid[:, 1], np.full(len(grid), 0.5)])   # beyond the arm
    scattered = rng.uniform([0.4, -0.6, 0.4], [1.4, 0.4, 1.4], (60, 3))   # no 3 cm neighbourhood holds 5 points
    no_z = _malformed()
    no_z.fields = no_z.fields[:2]
    goals = [
        (PlanCoverage.Goal(), "cloud is empty and it names no object_name"),
        (PlanCoverage.Goal(cloud=points_to_cloud([[0.6, -0.4, 0.55]])), "single valid point"),
        (PlanCoverage.Goal(cloud=points_to_cloud(np.full((50, 3), np.nan))), "NaN"),
        (PlanCoverage.Goal(cloud=points_to_cloud(scattered)), "no valid patch"),
        (PlanCoverage.Goal(cloud=points_to_cloud(far_plane)), "reachable"),
        (PlanCoverage.Goal(object_name="sofa"), "no object 'sofa' (known: "),
        (PlanCoverage.Goal(object_name="chair", method="dijkstra"), "unknown method 'dijkstra'"),
        (PlanCoverage.Goal(object_name="chair", cost_function="distance"), "unknown cost function 'distance'"),
        (PlanCoverage.Goal(cloud=no_z), "no field z"),
        (PlanCoverage.Goal(cloud=_malformed(width=1000, row_step=1000 * 12)), "the cloud's data holds"),
        (PlanCoverage.Goal(cloud=_malformed(row_step=4)), "row_step 4 is shorter"),
        (PlanCoverage.Goal(cloud=points_to_cloud(rng.uniform(0, 1, (6000, 3)))), "more than max_cloud_points = 5000"),
        # the toy car as scanned holds fewer points than the limit, but a denser cloud than the limit would not
        (PlanCoverage.Goal(cloud=_malformed(width=10**9)), "more than max_cloud_points = 5000"),
        (PlanCoverage.Goal(object_name="toy_car", ik_samples=100000), "at most 1000 are served"),
        (PlanCoverage.Goal(object_name="toy_car", method="joint_gtsp", ik_samples=20), "max_gtsp_nodes = 500"),
    ]
    for goal, expected in goals:
        started = time.monotonic()
        result = plan_coverage_goal(ros_graph, client, goal, 120)
        assert not result.success, expected
        assert expected in result.message, result.message
        assert "internal error" not in result.message, result.message
        assert planner.is_running(), planner.output()
        if "max_" in expected or "at most" in expected:   # the limits are checked before any planning
            assert time.monotonic() - started < 20, (expected, time.monotonic() - started)
    assert "chair" in plan_coverage_goal(ros_graph, client, PlanCoverage.Goal(object_name="sofa"), 60).message
    # ... and serves a good goal after them, here with the hierarchical Joint-GTSP (first step over the node's
    # first_step_ik_samples, second over the goal's 20 samples).
    good = PlanCoverage.Goal(object_name="toy_car", method="hierarchical_joint_gtsp", cost_function="effort",
                             ik_samples=20)
    served = plan_coverage_goal(ros_graph, client, good, 300)
    assert served.success, served.message
    assert served.message.startswith("hierarchical_joint_gtsp/effort, 20 IK samples")
    assert served.figures.surface_effort_rad > 0 and len(served.joint_trajectory.points) > 10


@pytest.fixture(scope="module")
def toy_car_cloud():
    return points_to_cloud(_toy_car_cloud())


def _long_goal(cloud) -> PlanCoverage.Goal:
    """A goal of a minute or two here: the Joint-GTSP over 20 IK samples per patch (4160 nodes in its largest
    component, whose all-pairs step alone takes about a minute)."""
    return PlanCoverage.Goal(cloud=cloud, method="joint_gtsp", cost_function="task_time", ik_samples=20)


def _planner_solving(ros_graph, cloud):
    """A planner two seconds into the solving stage of the long goal (well inside the Joint-GTSP's all-pairs
    step): (its process, the action client, the goal's handle)."""
    planner = start_coverage_planner(ros_graph)
    client = RaceFreeActionClient(ros_graph.context.node("coverage_probe"), PlanCoverage, "/plan_coverage")
    feedback = []
    handle = send_coverage_goal(ros_graph, client, _long_goal(cloud), feedback)
    assert handle.accepted
    ros_graph.wait_for(lambda: any(f.feedback.stage == "solving" for f in feedback), 120, "the solving stage")
    time.sleep(2.0)
    return planner, client, handle


def test_a_cancel_during_solving_ends_the_goal_at_once_and_a_busy_planner_rejects_goals(ros_graph, toy_car_cloud):
    planner, client, handle = _planner_solving(ros_graph, toy_car_cloud)
    result = handle.get_result_async()
    assert not result.done()
    second = send_coverage_goal(ros_graph, client, PlanCoverage.Goal(cloud=toy_car_cloud))
    assert not second.accepted   # one goal at a time
    asked = time.monotonic()
    handle.cancel_goal_async()
    ros_graph.wait_for(result.done, 30, "the cancelled goal's result")
    took = time.monotonic() - asked
    answer = result.result().result
    print(f"a cancel during the Joint-GTSP's solving ended the goal {took:.2f} s after it was sent")
    assert not answer.success and answer.message.startswith("cancelled after"), answer.message
    assert took < STOP_BOUND_S, f"the cancel took {took:.1f} s"
    assert planner.is_running()
    served = plan_coverage_goal(ros_graph, client,
                                PlanCoverage.Goal(cloud=toy_car_cloud, method="curvature_gtsp", ik_samples=3), 120)
    assert served.success, served.message


def test_sigint_during_solving_stops_the_node_within_seconds(ros_graph, toy_car_cloud):
    planner, _, _ = _planner_solving(ros_graph, toy_car_cloud)
    asked = time.monotonic()
    planner.process.send_signal(signal.SIGINT)
    ros_graph.wait_for(lambda: not planner.is_running(), 30, "coverage_planner to exit after SIGINT")
    took = time.monotonic() - asked
    print(f"SIGINT during the Joint-GTSP's solving: coverage_planner exited {took:.2f} s later")
    assert planner.process.returncode == 0, planner.output()
    assert took < EXIT_BOUND_S, f"coverage_planner took {took:.1f} s to stop:\n{planner.output()}"
    assert "aborted: the node is shutting down" in planner.output(), planner.output()
