"""The simulator as a Roomba driver stand-in, checked over topics against ground truth."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, LaserScan
from std_srvs.srv import Trigger

from cleanbot_msgs.msg import DirtSensorReading
from cleanbot_msgs.srv import GetDirtMap, SetSeed, SpreadDirt
from cleanbot_tools.images import msg_to_image
from cleanbot_tools.testing import wait_for

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _yaw(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _same_instant(odoms, truths):
    """The latest odometry and ground-truth messages of the same simulation step."""
    by_stamp = {round(_stamp(t), 6): t for t in list(truths)}
    odom = next(o for o in reversed(list(odoms)) if round(_stamp(o), 6) in by_stamp)
    return odom, by_stamp[round(_stamp(odom), 6)]


def _odometry_error_after_driving(ros_graph, config_dir, alpha: float) -> float:
    sim = ros_graph.start_node("cleanbot_sim", "sim", name=f"sim_{len(ros_graph.processes)}",
                               params_file=config_dir / "sim.yaml",
                               params={"real_time_factor": 4.0, "seed": 3, "scan_rate_hz": 0.0,
                                       # one command keeps the robot going however slowly this process runs
                                       "cmd_vel_timeout_s": 60.0,
                                       **{f"odom_alpha{i}": alpha for i in range(1, 5)}})
    node = ros_graph.context.node(f"odom_probe_{len(ros_graph.processes)}")
    odoms, truths = [], []
    node.create_subscription(Odometry, "/odom", odoms.append, 100)
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 100)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    ros_graph.wait_for(lambda: len(odoms) > 2 and len(truths) > 2 and cmd.get_subscription_count(), 30,
                       "odometry, ground truth, cmd_vel")
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.3, 0.4
    first_x = truths[-1].pose.position.x

    # The window is judged on the pairs it is measured with: /odom can arrive later than /ground_truth/pose, so
    # the latest pair of one step can be older than truths[-1] (a fresh-clone CI run measured from a pair taken
    # before the robot moved, and 6 s later had driven only half the window).
    def moving():
        cmd.publish(twist)
        return _same_instant(odoms, truths)[1].pose.position.x != first_x

    # Commands sent before discovery completes are lost: measure from a step at which the robot already moves.
    wait_for(moving, 30, "the robot to start moving")
    start_odom, start_truth = _same_instant(odoms, truths)

    def far_enough():
        cmd.publish(twist)
        return _stamp(_same_instant(odoms, truths)[1]) - _stamp(start_truth) > 6.0

    wait_for(far_enough, 30, "6 s of simulated driving")
    cmd.publish(Twist())
    odom, truth = _same_instant(odoms, truths)
    # Both motions expressed in their own start frames: odometry starts at the origin, ground truth at the start pose.
    yaw0 = _yaw(start_truth.pose.orientation)
    dx, dy = truth.pose.position.x - start_truth.pose.position.x, truth.pose.position.y - start_truth.pose.position.y
    truth_local = np.array([math.cos(yaw0) * dx + math.sin(yaw0) * dy, -math.sin(yaw0) * dx + math.cos(yaw0) * dy])
    oyaw0 = _yaw(start_odom.pose.pose.orientation)
    odx = odom.pose.pose.position.x - start_odom.pose.pose.position.x
    ody = odom.pose.pose.position.y - start_odom.pose.pose.position.y
    odom_local = np.array(
        [math.cos(oyaw0) * odx + math.sin(oyaw0) * ody, -math.sin(oyaw0) * odx + math.cos(oyaw0) * ody]
    )
    sim.stop()
    assert np.linalg.norm(truth_local) > 1.0
    return float(np.linalg.norm(truth_local - odom_local))


def test_odometry_drift_is_zero_without_noise_and_grows_with_it(ros_graph, config_dir):
    errors = [_odometry_error_after_driving(ros_graph, config_dir, alpha) for alpha in (0.0, 0.002, 0.2)]
    assert errors[0] < 1e-6
    assert 0 < errors[1] < errors[2]


def test_scan_camera_and_map_match_the_known_apartment(ros_graph, config_dir):
    ros_graph.start_node(
        "cleanbot_sim",
        "sim",
        params_file=config_dir / "sim.yaml",
        params={"camera_rate_hz": 5.0, "camera_width": 320, "camera_height": 240, "scan_noise_m": 0.005},
    )
    node = ros_graph.context.node("sensor_probe")
    scans, infos, depths, rgbs, maps = [], [], [], [], []
    node.create_subscription(LaserScan, "/scan", scans.append, qos_profile_sensor_data)
    node.create_subscription(CameraInfo, "/camera/depth/camera_info", infos.append, qos_profile_sensor_data)
    node.create_subscription(Image, "/camera/depth/image", depths.append, qos_profile_sensor_data)
    node.create_subscription(Image, "/camera/rgb/image_color", rgbs.append, qos_profile_sensor_data)
    node.create_subscription(OccupancyGrid, "/map", maps.append, LATCHED)
    ros_graph.wait_for(lambda: scans and infos and depths and rgbs and maps, 60, "scan, camera and map")

    # Laser at the start pose (1.0, 1.0, yaw 0): west and south wall faces 0.95 m away, the sofa 4.3 m to the north.
    scan = scans[-1]
    angles = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
    ranges = np.array(scan.ranges)

    def range_at(angle):
        return ranges[np.argmin(np.abs(np.angle(np.exp(1j * (angles - angle)))))]

    assert range_at(math.pi) == pytest.approx(0.95, abs=0.02)
    assert range_at(-math.pi / 2) == pytest.approx(0.95, abs=0.02)
    assert range_at(math.pi / 2) == pytest.approx(4.3, abs=0.02)
    assert scan.header.frame_id == "laser"

    # Camera: the kitchen doorway in the 0.1 m thick interior wall (faces at x = 4.95 and 5.05 m, door from y = 1.05
    # to 1.85 m). Seen from the start, the view through the door is bounded by the near corner (4.95, 1.05) on the
    # right and by the far corner (5.05, 1.85) of the other jamb on the left. Projected with camera_info's K, each
    # corner must sit within a pixel of the depth image's jump to the view through the door.
    info, depth_msg = infos[-1], depths[-1]
    assert depth_msg.encoding == "32FC1" and rgbs[-1].encoding == "rgb8"
    assert (info.width, info.height) == (depth_msg.width, depth_msg.height) == (320, 240)
    fx, cx, fy, cy = info.k[0], info.k[2], info.k[4], info.k[5]
    camera = np.array([1.0 + 0.12, 1.0, 0.30])
    depth = msg_to_image(depth_msg)
    wall_depth = 4.95 - camera[0]
    for corner_x, corner_y in ((4.95, 1.05), (5.05, 1.85)):
        z, x, y = corner_x - camera[0], -(corner_y - camera[1]), 0.0
        u, v = fx * x / z + cx, fy * y / z + cy
        row = depth[int(round(v))]
        through_door = np.flatnonzero(row > wall_depth + 1.0)
        boundary = through_door.max() + 0.5 if corner_y < 1.5 else through_door.min() - 0.5
        assert abs(boundary - u) <= 1.0, (corner_x, corner_y, boundary, u)
    assert np.abs(depth[120, 200] - wall_depth) < 0.03   # right of the door: the wall's face
    assert np.all(np.isnan(depth) | (depth >= 0.3))

    grid = maps[-1]
    assert grid.info.resolution == pytest.approx(0.05) and (grid.info.width, grid.info.height) == (160, 120)
    cells = np.array(grid.data).reshape(grid.info.height, grid.info.width)
    assert cells[60, 0] == 100 and cells[40, 50] == 0


def test_a_recorded_map_is_what_the_robot_gets_on_map_while_the_walls_stay_true(ros_graph, config_dir):
    """apartment_recorded: /map is the grid our SLAM recorded (its own geometry, unknown cells kept), the laser
    still measures the scenario's true walls."""
    from cleanbot_models.occupancy_map_file import UNKNOWN, read_occupancy_grid
    from cleanbot_models.scenario import find_scenario
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml",
                         params={"scenario": "apartment_recorded", "scan_noise_m": 0.005})
    node = ros_graph.context.node("map_probe")
    scans, maps = [], []
    node.create_subscription(LaserScan, "/scan", scans.append, qos_profile_sensor_data)
    node.create_subscription(OccupancyGrid, "/map", maps.append, LATCHED)
    ros_graph.wait_for(lambda: scans and maps, 60, "scan and map")
    geometry, cells = read_occupancy_grid(find_scenario("apartment_recorded").robot_map)
    info = maps[-1].info
    assert (info.width, info.height) == (geometry.width, geometry.height)
    assert info.resolution == pytest.approx(geometry.resolution_m)
    assert (info.origin.position.x, info.origin.position.y) == pytest.approx((geometry.origin_x_m,
                                                                             geometry.origin_y_m))
    received = np.array(maps[-1].data, np.int8).reshape(info.height, info.width)
    np.testing.assert_array_equal(received, cells)
    assert (received == UNKNOWN).any()
    scan = scans[-1]
    angles = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
    west = np.array(scan.ranges)[np.argmin(np.abs(np.angle(np.exp(1j * (angles - math.pi)))))]
    assert west == pytest.approx(0.95, abs=0.02)          # the true west wall, 0.95 m from the start


def test_dirt_is_removed_with_p_clean_and_the_sensor_counts_it(ros_graph, config_dir):
    """Statistical check over seeded passes: fully covered cells lose p_clean of their dirt (binomial), the
    sensor's counts have the removed amount as mean (Poisson), cells never driven over keep their dirt."""
    p_clean = 0.6
    ros_graph.start_node(
        "cleanbot_sim",
        "sim",
        params_file=config_dir / "sim.yaml",
        params={"real_time_factor": 6.0, "p_clean": p_clean, "scan_rate_hz": 0.0, "cmd_vel_timeout_s": 60.0},
    )
    node = ros_graph.context.node("dirt_probe")
    ctx = ros_graph.context
    readings, truths = [], []
    node.create_subscription(DirtSensorReading, "/dirt_sensor", readings.append, 1000)
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 100)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    ros_graph.wait_for(lambda: truths and cmd.get_subscription_count(), 30, "ground truth and cmd_vel")

    # A strip of 10 x 2 cells right ahead of the start (1.0, 1.0): x in [1.5, 2.5), y in [0.9, 1.1).
    xs, ys = np.meshgrid(np.arange(1.55, 2.5, 0.1), [0.95, 1.05])
    removed_fractions, count_minus_removed, removed_totals = [], [], []
    for seed in range(6):
        assert ctx.call(node, SetSeed, "/sim/set_seed", SetSeed.Request(seed=seed)).success
        assert ctx.call(node, Trigger, "/sim/reset", Trigger.Request()).success
        wait_for(lambda: truths[-1].pose.position.x < 1.5, 10, "ground truth after the reset")
        before = ctx.call(node, GetDirtMap, "/ground_truth/dirt", GetDirtMap.Request()).map
        response = ctx.call(
            node,
            SpreadDirt,
            "/sim/spread_dirt",
            SpreadDirt.Request(x_m=xs.ravel().tolist(), y_m=ys.ravel().tolist(), amount=[100] * xs.size),
        )
        assert response.success and response.specks_added == 100 * xs.size
        start_count = len(readings)
        forward = Twist()
        forward.linear.x = 0.3
        cmd.publish(forward)
        wait_for(lambda: truths[-1].pose.position.x > 3.0, 60, "the robot to pass the dirty strip")
        cmd.publish(Twist())
        stopped_at = _stamp(truths[-1])
        wait_for(lambda count=start_count, stop=stopped_at: len(readings) > count and _stamp(readings[-1]) > stop + 0.5,
                 20, "the dirt readings up to after the stop")
        after = ctx.call(node, GetDirtMap, "/ground_truth/dirt", GetDirtMap.Request()).map
        b = np.array(before.expected_dirt).reshape(60, 80)
        a = np.array(after.expected_dirt).reshape(60, 80)
        strip = (slice(9, 11), slice(15, 25))
        removed_fractions.append(1.0 - a[strip].sum() / (b[strip].sum() + 100 * xs.size))
        untouched = np.ones_like(a, dtype=bool)
        untouched[7:13, :] = False           # the swath of the robot's row, with margin
        # dirt falls all the time (Eq. 6.1): cells never driven over only gain
        assert (a[untouched] >= b[untouched]).all(), "cells never driven over lost dirt"
        # over the swath only: elsewhere dirt keeps falling (the kitchen gets 20 specks a cell an hour)
        swath = (slice(7, 13), slice(5, 35))
        removed = (b[swath].sum() + 100 * xs.size) - a[swath].sum()
        counted = sum(r.count for r in readings[start_count:])
        count_minus_removed.append(counted - removed)
        removed_totals.append(removed)

    runs = len(removed_fractions)
    specks = 100 * xs.size + 2   # per run, about (the initial pollution adds a few)
    sd_fraction = math.sqrt(p_clean * (1 - p_clean) / specks / runs)
    assert np.mean(removed_fractions) == pytest.approx(p_clean, abs=4 * sd_fraction)
    assert abs(np.mean(count_minus_removed)) < 4 * math.sqrt(np.mean(removed_totals) / runs)


def test_bad_inputs_are_reported_and_the_simulator_keeps_running(ros_graph, config_dir):
    sim = ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml")
    node = ros_graph.context.node("bad_input_probe")
    clocks = []
    node.create_subscription(Clock, "/clock", clocks.append, 10)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    ros_graph.wait_for(lambda: clocks and cmd.get_subscription_count(), 30, "the simulator")
    nan = Twist()
    nan.linear.x = float("nan")
    cmd.publish(nan)
    sim.wait_for_output("ignored /cmd_vel with non-finite values", 10)
    response = ros_graph.context.call(node, SpreadDirt, "/sim/spread_dirt",
                                      SpreadDirt.Request(x_m=[50.0], y_m=[1.0], amount=[3]))
    assert not response.success and "outside the dirt map" in response.message
    response = ros_graph.context.call(
        node, SpreadDirt, "/sim/spread_dirt", SpreadDirt.Request(x_m=[1.0], y_m=[], amount=[3])
    )
    assert not response.success and "same length" in response.message
    seen = len(clocks)
    wait_for(lambda: len(clocks) > seen + 10, 10, "the clock to keep running")
    assert sim.is_running()
