"""The simulator as a PR2 driver stand-in, over topics and the arm action: limits, execution, wiping."""
import numpy as np
from builtin_interfaces.msg import Duration
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cleanbot_models.pr2 import RIGHT_ARM_JOINTS
from cleanbot_models.scenario import find_scenario
from cleanbot_msgs.action import ExecuteTrajectory
from cleanbot_sim.manipulation import ManipulationSimulation
from cleanbot_sim.table_surface import PAINT
from cleanbot_tools.actions import RaceFreeActionClient
from cleanbot_tools.images import msg_to_image
from cleanbot_tools.testing import wait_for, wait_for_action_server
from helpers import CONFIG


def _trajectory(times, points, names=RIGHT_ARM_JOINTS) -> JointTrajectory:
    msg = JointTrajectory(joint_names=list(names))
    for t, q in zip(times, points):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in q],
                                               time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))))
    return msg


def _execute(client, trajectory, timeout_s=60.0):
    wait_for_action_server(wait_for, client, 30, "the arm action server")
    goal = client.send_goal_async(ExecuteTrajectory.Goal(trajectory=trajectory))
    wait_for(goal.done, 10, "the goal to be answered")
    result = goal.result().get_result_async()
    wait_for(result.done, timeout_s, "the trajectory's result")
    return result.result().result


def test_pr2_arm_rejects_bad_trajectories_executes_good_ones_and_wipes_paint(ros_graph, tmp_path):
    # The ch. 5 table with paint that always comes off, so the test is exact.
    (tmp_path / "certain_table.yaml").write_text(
        "base: table\ntable:\n  center: [0.58, -0.2]\n  size: [0.46, 0.7]\n"
        "  height_m: 0.6\n  paint_spots: 6\n  seed: 1\n  p_remove_paint: 1.0\n"
    )
    ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                         params={"scenario": "certain_table", "scenario_dir": str(tmp_path), "real_time_factor": 2.0,
                                 "camera_rate_hz": 2.0, "camera_width": 320, "camera_height": 240})
    model = ManipulationSimulation(find_scenario("certain_table", [tmp_path]))
    node = ros_graph.context.node("pr2_probe")
    states, images, infos = [], [], []
    node.create_subscription(JointState, "/joint_states", states.append, 50)
    node.create_subscription(Image, "/camera/rgb/image_color", images.append, qos_profile_sensor_data)
    node.create_subscription(CameraInfo, "/camera/rgb/camera_info", infos.append, qos_profile_sensor_data)
    client = RaceFreeActionClient(node, ExecuteTrajectory, "/arm_controller/execute_trajectory")
    ros_graph.wait_for(lambda: states and images and infos, 60, "joint states and the head camera")

    def arm_now():
        last = states[-1]
        return np.array([last.position[list(last.name).index(n)] for n in RIGHT_ARM_JOINTS])

    start = arm_now()
    assert np.allclose(start, model.pr2.arm_positions(), atol=1e-9)

    bad = start.copy()
    bad[3] = 0.5
    result = _execute(client, _trajectory([2.0], [bad]))
    assert not result.success and "r_elbow_flex_joint = 0.5000 rad is outside its limits" in result.message
    fast = start.copy()
    fast[0] += 1.0
    result = _execute(client, _trajectory([0.1], [fast]))
    assert not result.success and "above its limit of 2.088 rad/s" in result.message

    goal = start + np.array([0.3, 0.1, -0.2, 0.2, 0.5, 0.2, -0.4])
    result = _execute(client, _trajectory([1.5, 3.0], [(start + goal) / 2, goal]))
    assert result.success and result.max_position_error_rad < 1e-6, result.message
    wait_for(lambda: np.allclose(arm_now(), goal, atol=1e-3), 10, "/joint_states at the goal")

    # Wipe the painted cell nearest the middle of the workspace, then take the arm out of the camera's view.
    xs, ys = model.table.cell_centres()
    paint = np.argwhere(model.table.classes == PAINT)
    r, c = paint[np.argmin(np.hypot(xs[paint[:, 0], paint[:, 1]] - 0.55, ys[paint[:, 0], paint[:, 1]] + 0.2))]
    model.pr2.set_arm(goal)
    hover, touch = (_tool_over(model, xs[r, c], ys[r, c], height) for height in (0.05, 0.0))
    k = infos[-1].k
    optical = np.linalg.inv(model.pr2.head_camera_pose()) @ np.array([xs[r, c], ys[r, c], model.table.setup.top_z, 1.0])
    u, v = int(round(k[0] * optical[0] / optical[2] + k[2])), int(round(k[4] * optical[1] / optical[2] + k[5]))
    before = msg_to_image(images[-1])[v, u].astype(int)
    assert np.linalg.norm(before - model.table.setup.paint_color) < 40
    result = _execute(client, _trajectory([3.0, 4.5, 6.0, 9.0], [hover, touch, hover, start]))
    assert result.success and result.cells_changed >= 1, result.message
    seen = len(images)
    wait_for(lambda: len(images) > seen + 1, 30, "the next head-camera images")
    after = msg_to_image(images[-1])[v, u].astype(int)
    cloth = model.table.colors[model.table.cloth[r, c]].astype(int)
    assert np.linalg.norm(after - cloth) < 40, (before, after)
    model.close()


def _tool_over(sim, x, y, height):
    q = sim.pr2.inverse_kinematics(sim.tool_target_over(x, y, height))
    assert q is not None, (x, y, height)
    return q
