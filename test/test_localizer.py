"""The localizer on the simulator (issue 14, item 1): sim (apartment, odometry noise on, laser on) -> localizer ->
pose; path_follower drives a 12 m route on the ground truth. The estimate stays within a few centimetres of the
ground truth, map -> odom goes out on /tf, and after the robot is carried back to its start (the simulator's reset:
a kidnapping) an initialpose there re-initialises the filter, which then tracks again."""
import math

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from cleanbot_models.planar import pose_to_xy_yaw, quaternion_of_yaw
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s
from helpers import CONFIG, start_sim_and_localizer

# nav2's system test accepts 0.25 m; the issue asks for five times better over a 10 m drive.
MEAN_ERROR_BOUND_M = 0.05
ROUTE = [4.0, 1.0, 4.0, 1.45, 6.5, 1.45, 6.5, 1.9, 6.5, 1.45, 4.0, 1.45, 4.0, 1.0, 1.5, 1.0]   # 12.3 m from (1, 1)
START = (1.0, 1.0, 0.0)   # the apartment's start pose


def _errors(estimates, truths) -> np.ndarray:
    """Translational error of every estimate against the ground-truth pose of the same stamp (within 5 ms)."""
    truth_stamps = np.array([stamp_to_s(t.header.stamp) for t in truths])
    errors = []
    for estimate in estimates:
        stamp = stamp_to_s(estimate.header.stamp)
        k = int(np.argmin(np.abs(truth_stamps - stamp)))
        if abs(truth_stamps[k] - stamp) <= 0.005:
            p, q = estimate.pose.pose.position, truths[k].pose.position
            errors.append(math.hypot(p.x - q.x, p.y - q.y))
    return np.array(errors)


def _drive(ros_graph, waypoints, name):
    drive = ros_graph.start_node("cleanbot_dirt", "path_follower", "-r", "pose:=/ground_truth/pose", name=name,
                                 params_file=CONFIG / "path_follower.yaml",
                                 params={"use_sim_time": True, "waypoints": waypoints})
    ros_graph.wait_for(lambda: not drive.is_running(), 180, f"{name} to reach its last waypoint")
    assert drive.stop() == 0, drive.output()   # it ended by itself: marked stopped, not dead, for later waits


def test_the_localizer_tracks_a_12_m_drive_and_recovers_from_a_kidnapping(ros_graph):
    node = ros_graph.context.node("localizer_probe")
    estimates, truths, clouds, transforms = [], [], [], []
    node.create_subscription(PoseWithCovarianceStamped, "/pose", estimates.append, 1000)
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, 10000)
    node.create_subscription(PoseArray, "/particles", clouds.append, 10)
    node.create_subscription(TFMessage, "/tf", lambda m: transforms.extend(
        t for t in m.transforms if t.child_frame_id == "odom"), 100)
    initial = node.create_publisher(PoseWithCovarianceStamped, "/initialpose", 10)
    localizer = start_sim_and_localizer(ros_graph)
    _drive(ros_graph, ROUTE, "drive_route")
    ros_graph.wait_for(lambda: len(estimates) > 50, 10, "the localizer's estimates")
    travelled = sum(math.dist(a, b) for a, b in zip([START[:2]] + list(zip(ROUTE[::2], ROUTE[1::2])),
                                                      list(zip(ROUTE[::2], ROUTE[1::2]))))
    errors = _errors(estimates, truths)
    print(f"localizer over {travelled:.1f} m: {len(errors)} estimates, mean error {errors.mean() * 100:.1f} cm, "
          f"max {errors.max() * 100:.1f} cm")
    assert len(errors) > 0.8 * len(estimates) and travelled > 10.0
    assert errors.mean() < MEAN_ERROR_BOUND_M, (errors.mean(), errors.max())
    assert len(clouds[-1].poses) == 500 and clouds[-1].header.frame_id == "map"
    assert transforms and transforms[-1].header.frame_id == "map"

    # The kidnapping: the simulator carries the robot back to its start; the filter is told so.
    reset = ros_graph.context.call(node, Trigger, "/sim/reset", Trigger.Request())
    assert reset.success, reset.message
    told = PoseWithCovarianceStamped()
    told.header.frame_id = "map"
    told.pose.pose.position.x, told.pose.pose.position.y = START[0], START[1]
    q = quaternion_of_yaw(START[2])
    told.pose.pose.orientation.z, told.pose.pose.orientation.w = q[2], q[3]
    covariance = np.zeros((6, 6))
    covariance[0, 0] = covariance[1, 1] = 0.04
    covariance[5, 5] = 0.02
    told.pose.covariance = covariance.ravel().tolist()
    initial.publish(told)
    localizer.wait_for_output("re-initialised at (1.00, 1.00, 0.00)", 10)
    after = len(estimates)
    _drive(ros_graph, [3.0, 1.0], "drive_after_kidnapping")
    # The filter followed the robot to where it was sent: an estimate comes near the goal, within the follower's
    # goal tolerance (5 cm), the distance the robot may drive after it (update_min_d, 5 cm) and the estimate's
    # error (MEAN_ERROR_BOUND_M). CI once measured 10.8 cm here (4.9 cm goal, 3.2 cm estimate error). Under load
    # the filter runs behind the drive (CI once read its last estimate 0.5 m short, the drive just ended), so it
    # is given time to catch up; the estimates' errors against the truth of their own stamps are checked below.
    def near_the_goal():
        x, y, _ = pose_to_xy_yaw(estimates[-1].pose.pose)
        return math.hypot(x - 3.0, y - 1.0) < 0.05 + 0.05 + MEAN_ERROR_BOUND_M
    ros_graph.wait_for(lambda: len(estimates) > after + 10 and near_the_goal(), 20,
                       "an estimate near the goal after the kidnapping")
    late = _errors(estimates[after:], truths)
    print(f"after the kidnapping: mean error {late.mean() * 100:.1f} cm, last {late[-1] * 100:.1f} cm")
    assert late.mean() < MEAN_ERROR_BOUND_M and late[-1] < MEAN_ERROR_BOUND_M, late


def test_bad_input_is_refused_with_its_reason_and_the_filter_goes_on(ros_graph):

    node = ros_graph.context.node("localizer_probe")
    estimates, odometry = [], []
    node.create_subscription(PoseWithCovarianceStamped, "/pose", estimates.append, 100)
    node.create_subscription(Odometry, "/odom", lambda m: odometry.append(stamp_to_s(m.header.stamp)), 100)
    publishers = {"initialpose": node.create_publisher(PoseWithCovarianceStamped, "/initialpose", 10),
                  "odom": node.create_publisher(Odometry, "/odom", 10),
                  "scan": node.create_publisher(LaserScan, "/scan", 10),
                  "map": node.create_publisher(OccupancyGrid, "/map", LATCHED)}
    ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                         params={"scenario": "apartment", "real_time_factor": 2.0})
    localizer = ros_graph.start_node("cleanbot_dirt", "localizer", params_file=CONFIG / "localizer.yaml",
                                     params={"use_sim_time": True, "initial_pose_x": START[0],
                                             "initial_pose_y": START[1], "initial_cov_xx": 0.01,
                                             "initial_cov_yy": 0.01, "initial_cov_aa": 0.01,
                                             # an update on every scan of the robot standing still
                                             "update_min_d": 0.0, "update_min_a": 0.0})
    ros_graph.wait_for(lambda: estimates, 30, "a first estimate")
    ros_graph.wait_for(lambda: all(p.get_subscription_count() for p in publishers.values()), 10, "the subscriptions")

    wrong_frame = PoseWithCovarianceStamped()
    wrong_frame.header.frame_id = "odom"
    not_psd = PoseWithCovarianceStamped()
    not_psd.header.frame_id = "map"
    covariance = np.zeros((6, 6))
    covariance[0, 0] = -1.0
    not_psd.pose.covariance = covariance.ravel().tolist()
    nan_odometry = Odometry()
    nan_odometry.pose.pose.position.x = math.nan
    short_scan = LaserScan(angle_min=-1.0, angle_max=1.0, angle_increment=0.1, ranges=[1.0] * 5, range_max=6.0)
    short_scan.header.frame_id = "base_link"
    empty_map = OccupancyGrid()
    unknown_map = OccupancyGrid()
    unknown_map.header.frame_id = "map"
    unknown_map.info.width, unknown_map.info.height, unknown_map.info.resolution = 20, 10, 0.05
    unknown_map.info.origin.orientation.w = 1.0
    unknown_map.data = [-1] * 200
    cases = [
        ("initialpose", wrong_frame, "ignored an initialpose in frame 'odom'"),
        ("initialpose", not_psd, "ignored an initialpose: the initial covariance must be symmetric positive"),
        ("odom", nan_odometry, "ignored odometry with a non-finite pose"),
        ("scan", short_scan, "ignored a scan of 5 ranges whose angles say 21"),
        ("map", empty_map, "ignored a map of 0x0 cells"),
        ("map", unknown_map, "ignored a map of 20x10 cells with 200 values: it has no occupied cell"),
    ]
    for topic, message, reason in cases:
        publishers[topic].publish(message)
        localizer.wait_for_output(reason, 10)
        assert localizer.is_running()
    # A scan with no return at all (NaN and infinite ranges) at the time of the latest estimate: an update that
    # weighs nothing. The estimate that answers it is the one before, bar the motion noise of a still robot.
    blind = LaserScan(angle_min=-1.0, angle_max=1.0, angle_increment=0.1, range_max=6.0,
                      ranges=[math.nan, math.inf] * 10 + [math.nan])
    blind.header.frame_id, blind.header.stamp = "base_link", estimates[-1].header.stamp
    publishers["scan"].publish(blind)
    ros_graph.wait_for(lambda: sum(e.header.stamp == blind.header.stamp for e in estimates) >= 2, 10,
                       "the estimate of the blind scan")
    # An odometry teleport 2 s ahead of the simulator's (its own odometry until then comes late and is ignored),
    # then the simulator's back where it was: two breaks; neither moves the particles. The lead is on the probe's
    # copy of the odometry, which lags the localizer's on a loaded machine: half a second (a quarter second of wall
    # time at the real-time factor 2) was once behind the localizer's newest, and the teleport was ignored as late.
    teleport = Odometry()
    teleport.header.frame_id, teleport.child_frame_id = "odom", "base_link"
    teleport.header.stamp = s_to_stamp(odometry[-1] + 2.0)
    teleport.pose.pose.position.x, teleport.pose.pose.orientation.w = 50.0, 1.0
    publishers["odom"].publish(teleport)
    localizer.wait_for_output("odometry broke off (the odometry jumped", 10)
    ros_graph.wait_for(lambda: localizer.output().count("odometry broke off") >= 2, 20, "the second odometry break")
    # The clock going back (a bag played again) by more than the second that counts as late odometry: one more
    # break. On a loaded machine the simulated clock may still be under a second here (CI: 0.5 s), so wait for it.
    ros_graph.wait_for(lambda: odometry[-1] > 3.0, 30, "the simulated clock past 3 s")
    back = Odometry()
    back.header.frame_id, back.child_frame_id = "odom", "base_link"
    back.header.stamp = s_to_stamp(odometry[-1] - 2.0)
    back.pose.pose.orientation.w = 1.0
    publishers["odom"].publish(back)
    localizer.wait_for_output("the clock went back", 10)
    assert localizer.is_running()
    # The filter still has the simulator's map and the robot where it stands (within twice the drive's bound: a
    # filter updated on every scan of a still robot grows overconfident, which update_min_d is there to avoid).
    count = len(estimates)
    ros_graph.wait_for(lambda: len(estimates) > count + 5, 20, "estimates after the bad input")
    x, y, _ = pose_to_xy_yaw(estimates[-1].pose.pose)
    assert math.hypot(x - START[0], y - START[1]) < 2 * MEAN_ERROR_BOUND_M, (x, y)
