"""The simulator's options for the ch. 6 and 7 experiments, over topics: the scenario's dock latched on dock_pose,
p_clean from the scenario and changed for the next reset, time advanced between traversals by ~/spread_dirt,
the Asus Xtion-like scan of config/sim_xtion.yaml (and the localizer on it), and bad values refused in one line."""
from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Trigger

from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_msgs.srv import GetDirtMap, SpreadDirt
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import stamp_to_s
from cleanbot_tools.testing import wait_for
from helpers import CONFIG, run_cleanbot

# The apartment's dirt section, so that a scenario built on it changes only p_clean (a top-level key replaces the
# base's whole section).
APARTMENT_DIRT = """  cell_size_m: 0.10
  base_rate_per_h: 0.5
  regions:
    - {name: kitchen, min: [5.05, 0.65], max: [8.0, 2.95], rate_per_h: 20.0}
    - {name: entrance, min: [5.05, 3.05], max: [7.4, 6.0], rate_per_h: 30.0}
  initial_pollution_h: 2.0
"""
# A strip of 10 x 2 dirt cells right ahead of the start (1.0, 1.0), x in [1.5, 2.5), y in [0.9, 1.1): the 0.30 m
# cleaning unit covers it whole when the robot drives straight east.
STRIP_X, STRIP_Y = np.meshgrid(np.arange(1.55, 2.5, 0.1), [0.95, 1.05])
STRIP = (slice(9, 11), slice(15, 25))


def _sim(ros_graph, *ros_args, **params):
    return ros_graph.start_node("cleanbot_sim", "sim", *ros_args, params_file=CONFIG / "sim.yaml",
                                params={"real_time_factor": 4.0, **params})


def _one_line_error(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2 and len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


def test_the_dock_is_latched_on_dock_pose_in_the_map_frame(ros_graph, tmp_path):
    (tmp_path / "undocked.yaml").write_text("base: apartment\ndock: null\n")   # no dock: the start pose
    node = ros_graph.context.node("dock_probe")
    docks = []
    node.create_subscription(PoseStamped, "/dock_pose", docks.append, LATCHED)
    _sim(ros_graph, scan_rate_hz=0.0)
    ros_graph.wait_for(lambda: docks, 30, "the dock pose")
    assert docks[0].header.frame_id == "map"
    assert pose_to_xy_yaw(docks[0].pose) == pytest.approx((0.3, 1.0, 0.0))   # config/scenarios/apartment.yaml

    late = ros_graph.context.node("late_dock_probe")         # latched: a planner that comes later hears it too
    later = []
    late.create_subscription(PoseStamped, "/dock_pose", later.append, LATCHED)
    ros_graph.wait_for(lambda: later, 10, "the dock pose for a late subscriber")
    ros_graph.processes[-1].stop()

    undocked = []
    node.create_subscription(PoseStamped, "/dock_pose", undocked.append, LATCHED)
    sim = _sim(ros_graph, scenario="undocked", scenario_dir=str(tmp_path), scan_rate_hz=0.0)
    ros_graph.wait_for(lambda: undocked, 30, "the dock pose of the scenario without a dock")
    assert pose_to_xy_yaw(undocked[-1].pose) == pytest.approx((1.0, 1.0, 0.0))      # its start pose
    sim.wait_for_output("dock at (1.00, 1.00, 0.00)", 10)


def test_p_clean_comes_from_the_scenario_and_a_new_one_applies_at_the_next_reset(ros_graph, tmp_path):
    (tmp_path / "thorough.yaml").write_text(f"base: apartment\ndirt:\n{APARTMENT_DIRT}  p_clean: 1.0\n")
    sim = _sim(ros_graph, scenario="thorough", scenario_dir=str(tmp_path), scan_rate_hz=0.0, cmd_vel_timeout_s=60.0)
    ctx = ros_graph.context
    node = ctx.node("p_clean_probe")
    truths, clocks = [], []
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 100)
    node.create_subscription(Clock, "/clock", clocks.append, 10)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    ros_graph.wait_for(lambda: truths and cmd.get_subscription_count(), 30, "ground truth and cmd_vel")
    assert "p_clean 1 (scenario's)" in sim.output()

    def dirt() -> np.ndarray:
        grid = ctx.call(node, GetDirtMap, "/ground_truth/dirt", GetDirtMap.Request()).map
        return np.array(grid.expected_dirt).reshape(grid.info.height, grid.info.width)

    def sweep_the_strip() -> tuple[np.ndarray, np.ndarray]:
        """The floor's dirt before and after the robot drove east from its start over the strip, 100 specks a cell
        added to it."""
        response = ctx.call(node, SpreadDirt, "/sim/spread_dirt",
                            SpreadDirt.Request(x_m=STRIP_X.ravel().tolist(), y_m=STRIP_Y.ravel().tolist(),
                                               amount=[100] * STRIP_X.size))
        assert response.success, response.message
        before = dirt()
        forward = Twist()
        forward.linear.x = 0.3
        cmd.publish(forward)
        wait_for(lambda: truths[-1].pose.position.x > 2.9, 60, "the robot to pass the strip")
        cmd.publish(Twist())
        wait_for(lambda: len({round(t.pose.position.x, 9) for t in truths[-10:]}) == 1, 20, "the robot to stand")
        return before, dirt()

    before, after = sweep_the_strip()
    # p_clean 1: the swept cells are clean, bar what fell on them since the pass (0.5 specks an hour a cell)
    assert before[STRIP].min() >= 100 and after[STRIP].max() <= 1 and after[STRIP].sum() <= 3

    # Between traversals: an hour passes at once (the clock jumps, the floor gets dirty by Eq. 6.1).
    clock_before = stamp_to_s(clocks[-1].clock)
    response = ctx.call(node, SpreadDirt, "/sim/spread_dirt", SpreadDirt.Request(advance_time_s=3600.0))
    assert response.success and response.specks_added > 0 and "the clock jumped 3600 s" in response.message
    wait_for(lambda: stamp_to_s(clocks[-1].clock) > clock_before + 3600.0, 10, "the clock an hour on")
    # what arrived by the advance, plus what fell while the probe asked (the floor gets about 8 specks a second)
    assert 0 <= dirt().sum() - (after.sum() + response.specks_added) < 200

    # A new p_clean is taken at the next reset (the reset request has no field for it): 0 removes nothing.
    request = SetParameters.Request(parameters=[Parameter("p_clean", value=0.0).to_parameter_msg()])
    (result,) = ctx.call(node, SetParameters, "/sim/set_parameters", request).results
    assert result.successful, result.reason
    sim.wait_for_output("p_clean 0 from the next ~/reset on", 10)
    request = SetParameters.Request(parameters=[Parameter("p_clean", value=1.5).to_parameter_msg()])
    (result,) = ctx.call(node, SetParameters, "/sim/set_parameters", request).results
    assert not result.successful and "p_clean = 1.5 is not a probability in [0, 1]" in result.reason
    reset = ctx.call(node, Trigger, "/sim/reset", Trigger.Request())
    assert reset.success and "p_clean 0" in reset.message, reset.message
    wait_for(lambda: truths[-1].pose.position.x < 1.5, 10, "the robot back at its start")
    before, after = sweep_the_strip()
    # nothing removed: every cell keeps its dirt, the strip gains at most what fell on it meanwhile
    assert (after >= before).all() and after[STRIP].sum() - before[STRIP].sum() <= 3
    assert "unexpected error" not in sim.output()


def _range_at(scan: LaserScan, angle: float) -> float:
    angles = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
    return float(np.asarray(scan.ranges)[np.argmin(np.abs(angles - angle))])


def test_the_xtion_scan_is_58_degrees_to_4_m_and_the_localizer_takes_it(ros_graph):
    node = ros_graph.context.node("xtion_probe")
    scans, estimates, truths = [], [], []
    node.create_subscription(LaserScan, "/scan", scans.append, qos_profile_sensor_data)
    node.create_subscription(PoseWithCovarianceStamped, "/pose", estimates.append, 100)
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 1000)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    _sim(ros_graph, "--params-file", str(CONFIG / "sim_xtion.yaml"), real_time_factor=2.0, cmd_vel_timeout_s=60.0)
    ros_graph.wait_for(lambda: scans, 30, "a scan")
    scan = scans[-1]
    assert len(scan.ranges) == 640 and scan.range_max == pytest.approx(4.0)
    assert math.degrees(scan.angle_min) == pytest.approx(-29.0, abs=1e-4)
    assert math.degrees(scan.angle_max) == pytest.approx(29.0, abs=1e-4)
    assert scan.angle_max - scan.angle_min == pytest.approx(scan.angle_increment * 639, abs=1e-6)
    ranges = np.asarray(scan.ranges)
    assert np.all(np.isinf(ranges) | (ranges <= 4.0 + 0.05))
    # From the start (1, 1) facing east: the south wall's face 0.95 m away 29 degrees to the right, the interior
    # wall's face 3.95 m ahead; 29 degrees to the left the living room is open for 4.5 m (the full laser's 6 m
    # reach the wall there): no return.
    assert _range_at(scan, math.radians(-29.0)) == pytest.approx(0.95 / math.sin(math.radians(29.0)), abs=0.04)
    assert _range_at(scan, 0.0) == pytest.approx(3.95, abs=0.04)
    assert math.isinf(_range_at(scan, math.radians(29.0)))

    localizer = ros_graph.start_node("cleanbot_dirt", "localizer", params_file=CONFIG / "localizer.yaml",
                                     params={"use_sim_time": True, "initial_pose_x": 1.0, "initial_pose_y": 1.0,
                                             "initial_cov_xx": 0.01, "initial_cov_yy": 0.01,
                                             "initial_cov_aa": 0.01})
    localizer.wait_for_output("map of", 30)
    # Its estimate comes after each filter update, which needs motion (the first one, on the first scan, may come
    # before our subscription has matched its publisher).
    ros_graph.wait_for(lambda: cmd.get_subscription_count(), 30, "the simulator's cmd_vel")
    forward = Twist()
    forward.linear.x, forward.angular.z = 0.3, 0.15
    cmd.publish(forward)
    ros_graph.wait_for(lambda: truths and truths[-1].pose.position.x > 2.5, 60, "1.5 m of driving")
    cmd.publish(Twist())
    ros_graph.wait_for(lambda: stamp_to_s(estimates[-1].header.stamp) > stamp_to_s(truths[-1].header.stamp) - 0.5,
                       10, "an estimate of the end of the drive")
    count = len(estimates)
    x, y, _ = pose_to_xy_yaw(estimates[-1].pose.pose)
    stamp = stamp_to_s(estimates[-1].header.stamp)
    truth = min(truths, key=lambda t: abs(stamp_to_s(t.header.stamp) - stamp)).pose.position
    print(f"{count} estimates on the Xtion scan; last error {math.hypot(x - truth.x, y - truth.y) * 100:.1f} cm")
    assert count > 10 and math.hypot(x - truth.x, y - truth.y) < 0.1
    assert "ignored a scan" not in localizer.output()


def test_bad_cleaning_options_are_one_line_errors(ros_domain_id, tmp_path):
    env = {"ROS_DOMAIN_ID": str(ros_domain_id), "ROS_LOG_DIR": str(tmp_path)}
    for value in ("1.5", "-0.5"):
        line = _one_line_error(run_cleanbot("run", "cleanbot_sim", "sim", "--ros-args", "-p", f"p_clean:={value}",
                                            env=env))
        assert f"parameter p_clean = {value} is not a probability in [0, 1]" in line
    (tmp_path / "walled.yaml").write_text("base: apartment\ndock: [5.0, 0.5, 0.0]\n")
    (tmp_path / "sloppy.yaml").write_text(f"base: apartment\ndirt:\n{APARTMENT_DIRT}  p_clean: 1.2\n")
    for scenario, why in (("walled", "dock (5, 0.5) is inside wall 5 (from (5, 0) to (5, 1))"),
                          ("sloppy", "dirt p_clean must be a probability in [0, 1], got 1.2")):
        line = _one_line_error(run_cleanbot("run", "cleanbot_sim", "sim", "--ros-args", "-p", f"scenario:={scenario}",
                                            "-p", f"scenario_dir:={tmp_path}", env=env))
        assert why in line and f"{scenario}.yaml" in line
