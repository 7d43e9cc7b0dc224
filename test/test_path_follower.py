"""path_follower (cleanbot_dirt) on the simulator: it follows a published nav_msgs/Path to its end, a path sent
mid-drive replaces the route and is followed to its own end, bad paths and poses leave the node alive with the old
route in force, and it drives on the localizer's estimate (PoseWithCovarianceStamped) to within 0.1 m of the goal
in truth, steering on it moved by the odometry between two estimates; a bumper contact makes it back off, and a
pose it keeps bumping on the way to is given up. The route logic itself (cleanbot_dirt.path_following) is tested
first, without ROS."""
from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path

from cleanbot_dirt.path_following import BumpRecovery, FollowerGains, Route, follow_command, path_points
from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_tools.qos import LATCHED
from helpers import CONFIG, next_log_line, run_cleanbot

START = (1.0, 1.0, 0.0)   # the apartment's start pose
TOLERANCE_M = 0.05        # config/path_follower.yaml's tolerance_m
# What the robot may roll on after the stop at the last pose: it slows to 1.5 m/s per metre of distance left, so it
# is below 0.08 m/s there and brakes at 1 m/s^2 within 4 mm, after one 50 ms control period (4 mm more).
BRAKING_M = 0.02


def _integrate(pose, v, w, dt):
    x, y, yaw = pose
    return x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw + w * dt


# --- the core ---------------------------------------------------------------------------------------------------
def test_follow_command_reaches_waypoints_behind_and_beside_the_robot():
    gains, pose = FollowerGains(), (0.0, 0.0, 0.0)
    for goal in [(-1.0, 0.5), (1.0, 1.0), (1.0, -1.0)]:
        for _ in range(3000):
            v, w, reached = follow_command(pose, goal, gains)
            if reached:
                break
            pose = _integrate(pose, v, w, 0.02)
        assert reached, goal
        assert math.dist(pose[:2], goal) <= gains.tolerance_m


def test_a_route_passes_the_poses_the_robot_stands_on_and_ends_at_its_last():
    gains = FollowerGains()
    # A replanned path begins where the robot is: its first two poses are within the tolerance.
    route, pose = Route([(0.0, 0.0), (0.03, 0.0), (1.0, 0.0), (1.0, 1.0)]), (0.0, 0.0, 0.0)
    v, w = route.steer(pose, gains)
    assert route.next == 2 and v > 0 and w == 0.0
    for _ in range(3000):
        if route.done:
            break
        pose = _integrate(pose, *route.steer(pose, gains), 0.02)
    assert route.done and math.dist(pose[:2], route.goal) <= gains.tolerance_m
    assert route.steer(pose, gains) == (0.0, 0.0)


def test_a_path_with_a_non_finite_position_is_refused_with_its_index():
    assert path_points([(0, 0), (1, 2)]) == ((0.0, 0.0), (1.0, 2.0))
    with pytest.raises(ValueError, match=r"path pose 1 of 3 is not finite: \(nan, 1.0\)"):
        path_points([(0.0, 0.0), (math.nan, 1.0), (2.0, 2.0)])


def test_a_contact_backs_the_robot_off_for_a_while_then_it_steers_on():
    recovery, route = BumpRecovery(1.0, 0.1, 3), Route([(1.0, 0.0), (2.0, 0.0)])
    assert recovery.command(0.0) is None
    assert recovery.bumped(5.0, route) is None
    assert recovery.command(5.5) == (-0.1, 0.0)
    assert recovery.bumped(5.6, route) is None and recovery.contacts == 1   # still backing off: the same contact
    assert recovery.command(6.0) is None
    assert route.steer((0.0, 0.0, 0.0), FollowerGains())[0] > 0


def test_a_pose_the_robot_keeps_bumping_on_the_way_to_is_given_up():
    recovery, route = BumpRecovery(1.0, 0.1, 3), Route([(1.0, 0.0), (2.0, 0.0)])
    assert recovery.bumped(0.0, route) is None and recovery.bumped(2.0, route) is None
    assert "gave up pose 1 of 2 (1.00, 0.00) after 3 contacts" == recovery.bumped(4.0, route)
    assert route.next == 1 and recovery.skipped == 1
    # the count starts again for the next pose, and a new route forgets it
    assert recovery.bumped(6.0, route) is None
    recovery.reset()
    assert recovery.command(6.5) is None


def test_without_a_backoff_time_a_contact_does_nothing():
    recovery, route = BumpRecovery(0.0, 0.1, 1), Route([(1.0, 0.0)])
    assert recovery.bumped(0.0, route) is None and recovery.command(0.1) is None and route.next == 0


@pytest.mark.parametrize("points", [[], [(0.0, 0.0)]])
def test_a_finished_route_takes_no_contact(points):
    route = Route(points)
    route.steer((0.0, 0.0, 0.0), FollowerGains())
    assert BumpRecovery(1.0, 0.1, 1).bumped(0.0, route) is None


# --- the node on the simulator -------------------------------------------------------------------------------------
def _path(points, frame="map") -> Path:
    msg = Path()
    msg.header.frame_id = frame
    for x, y in points:
        pose = PoseStamped()
        pose.header.frame_id = frame
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def _xy(truths) -> tuple[float, float]:
    p = truths[-1].pose.position
    return p.x, p.y


def _standing(truths) -> bool:
    recent = truths[-10:]
    return len(recent) == 10 and len({(round(t.pose.position.x, 6), round(t.pose.position.y, 6)) for t in recent}) == 1


class _Drive:
    """The sim (apartment) and a path_follower on a topic of poses; the test publishes paths and watches truth."""

    def __init__(self, ros_graph, name: str, pose_topic: str, **params):
        self.graph = ros_graph
        self.node = ros_graph.context.node(f"{name}_probe")
        self.truths: list[PoseStamped] = []
        self.node.create_subscription(PoseStamped, "/ground_truth/pose", self.truths.append, 10000)
        self.paths = self.node.create_publisher(Path, "/path", LATCHED)
        self.follower = ros_graph.start_node("cleanbot_dirt", "path_follower", "-r", f"pose:={pose_topic}", name=name,
                                             params_file=CONFIG / "path_follower.yaml",
                                             params={"use_sim_time": True, **params})
        self.seen = 0

    def send(self, points, frame="map") -> None:
        self.graph.wait_for(lambda: self.paths.get_subscription_count() > 0, 30, "the follower's path subscription")
        self.paths.publish(_path(points, frame))

    def log(self, text: str, timeout_s: float = 60.0) -> str:
        """The follower's next log line holding text (after the previous one asked for)."""
        line, self.seen = next_log_line(self.graph, self.follower, self.seen, text, timeout_s, "the follower's log")
        return line

    def wait_until_moved(self, from_xy, distance_m: float, what: str) -> None:
        self.graph.wait_for(lambda: self.truths and math.dist(_xy(self.truths), from_xy) > distance_m, 60, what)

    def stop_position(self) -> tuple[float, float]:
        self.graph.wait_for(lambda: _standing(self.truths), 20, "the robot to stand")
        return _xy(self.truths)


def _start_sim(ros_graph, **params):
    return ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                                params={"scenario": "apartment", "real_time_factor": 2.0, **params})


def test_a_path_is_followed_to_its_end_and_a_path_sent_mid_drive_replaces_it(ros_graph):
    _start_sim(ros_graph, scan_rate_hz=0.0)
    drive = _Drive(ros_graph, "follower", "/ground_truth/pose", exit_at_end=False)
    drive.log("waiting for a path")
    ros_graph.wait_for(lambda: drive.truths, 30, "ground truth")

    first = [(1.0, 1.0), (2.5, 1.0), (2.5, 2.0)]                 # 2.5 m from the start, beginning where it stands
    drive.send(first)
    assert "following a path of 3 poses to (2.50, 2.00)" in drive.log("following a path")
    drive.log("reached the end of the route")
    assert math.dist(drive.stop_position(), first[-1]) <= TOLERANCE_M + BRAKING_M
    assert drive.follower.is_running()                          # exit_at_end: false, it waits for the next path
    drive.log("waiting for the next path")

    # A 4 m path west; after half a metre of it, a replacement towards the kitchen door.
    drive.send([(2.5, 2.0), (1.5, 2.0), (1.5, 3.0), (1.0, 3.0)])
    drive.log("following a path of 4 poses")
    drive.wait_until_moved((2.5, 2.0), 0.5, "the robot to drive half a metre of the second path")
    replacement = [(3.0, 2.5), (4.0, 1.45)]
    drive.send(replacement)
    assert "replaced the route by a path of 2 poses to (4.00, 1.45)" in drive.log("replaced the route")
    line = drive.log("reached the end of the route")
    assert "2 of 2 poses" in line, line
    assert math.dist(drive.stop_position(), replacement[-1]) <= TOLERANCE_M + BRAKING_M
    assert "unexpected error" not in drive.follower.output()


def test_bad_paths_and_poses_leave_the_node_alive_and_the_old_route_in_force(ros_graph):
    _start_sim(ros_graph, scan_rate_hz=0.0)
    drive = _Drive(ros_graph, "follower", "/ground_truth/pose", exit_at_end=False)
    ros_graph.wait_for(lambda: drive.truths, 30, "ground truth")
    route = [(3.0, 1.0), (3.0, 2.0), (2.0, 2.0)]
    drive.send(route)
    drive.log("following a path of 3 poses")
    drive.wait_until_moved(START[:2], 0.3, "the robot to set off")

    drive.send([(2.0, 1.0), (math.nan, 1.5)])
    assert "refused a path: path pose 1 of 2 is not finite" in drive.log("refused a path")
    drive.send([(2.0, 1.0), (2.0, 2.0)], frame="odom")
    assert "refused a path in frame 'odom': the poses are in 'map'" in drive.log("refused a path in frame")
    mixed = _path([(2.0, 1.0), (2.0, 2.0)])
    mixed.poses[1].header.frame_id = "base_link"
    drive.graph.wait_for(lambda: drive.paths.get_subscription_count() > 0, 10, "the subscription")
    drive.paths.publish(mixed)
    assert "with poses in ['base_link']" in drive.log("refused a path in frame 'map'")
    # NaN poses on the pose topic: ignored, logged once.
    nan_pose = PoseStamped()
    nan_pose.header.frame_id = "map"
    nan_pose.pose.position.x = math.nan
    nan_publisher = drive.node.create_publisher(PoseStamped, "/ground_truth/pose", 10)
    ros_graph.wait_for(lambda: nan_publisher.get_subscription_count() >= 2, 10, "the follower on our pose publisher")
    for _ in range(3):
        nan_publisher.publish(nan_pose)
    drive.log("ignored a pose with NaN or infinite values")

    # The old route goes on to its end.
    line = drive.log("reached the end of the route", 90)
    assert "3 of 3 poses" in line, line
    assert math.dist(drive.stop_position(), route[-1]) <= TOLERANCE_M + BRAKING_M
    assert drive.follower.output().count("ignored a pose with NaN") == 1

    # An empty path mid-drive is a stop: the robot stands where it is, the node waits for the next path.
    drive.send([(2.0, 1.0), (1.0, 1.0)])
    drive.log("following a path of 2 poses")
    drive.wait_until_moved(route[-1], 0.3, "the robot to set off again")
    drive.send([])
    drive.log("an empty path: stopped here and dropped the route")
    stopped_at = drive.stop_position()
    assert math.dist(stopped_at, (1.0, 1.0)) > 0.3 and drive.follower.is_running()
    drive.send([(1.0, 1.0)])
    drive.log("reached the end of the route")
    assert math.dist(drive.stop_position(), (1.0, 1.0)) <= TOLERANCE_M + BRAKING_M
    assert "unexpected error" not in drive.follower.output()
    assert drive.follower.stop() == 0
    assert "ignored 3 poses with NaN or infinite values" in drive.follower.output()

    # Waypoints that take longer than timeout_s: status 1, with exit_at_end (the default).
    # (on a topic of paths of its own: /path holds our last path, latched, which would replace its waypoints)
    late = ros_graph.start_node("cleanbot_dirt", "path_follower", "-r", "pose:=/ground_truth/pose", "-r",
                                "path:=/late/path", name="late",
                                params_file=CONFIG / "path_follower.yaml",
                                params={"use_sim_time": True, "waypoints": [7.5, 5.5], "timeout_s": 1.0})
    ros_graph.wait_for(lambda: not late.is_running(), 60, "the follower to give up")
    assert late.stop() == 1 and "timed out after 1 s at pose 1 of 1" in late.output(), late.output()


def test_a_robot_that_bumps_backs_off_and_gives_a_pose_behind_a_wall_up(ros_graph):
    _start_sim(ros_graph, scan_rate_hz=0.0)
    drive = _Drive(ros_graph, "follower", "/ground_truth/pose", exit_at_end=False)
    ros_graph.wait_for(lambda: drive.truths, 30, "ground truth")
    drive.send([(1.0, -0.5), (1.5, 1.0)])                       # the first pose is behind the south wall (y = 0)
    assert "bumper contact at" in drive.log("backing off")
    line = drive.log("gave up pose 1 of 2 (1.00, -0.50) after 3 contacts")
    line = drive.log("reached the end of the route", 90)
    assert "2 of 2 poses" in line and "3 bumper contacts so far, 1 poses given up" in line, line
    assert math.dist(drive.stop_position(), (1.5, 1.0)) <= TOLERANCE_M + BRAKING_M


def test_a_bad_pose_type_is_a_one_line_error(ros_domain_id, tmp_path):
    result = run_cleanbot("run", "cleanbot_dirt", "path_follower", "--ros-args", "-p", "pose_type:=odometry",
                          env={"ROS_DOMAIN_ID": str(ros_domain_id), "ROS_LOG_DIR": str(tmp_path)})
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert "parameter 'pose_type' must be one of pose_stamped, pose_with_covariance, not 'odometry'" in lines[0]


def test_the_follower_drives_on_the_localizer_estimate_to_within_a_decimetre_of_the_goal(ros_graph):
    _start_sim(ros_graph, seed=4, odom_alpha1=0.02, odom_alpha2=0.02, odom_alpha3=0.02, odom_alpha4=0.02)
    localizer = ros_graph.start_node("cleanbot_dirt", "localizer", params_file=CONFIG / "localizer.yaml",
                                     params={"use_sim_time": True, "initial_pose_x": START[0],
                                             "initial_pose_y": START[1], "initial_cov_xx": 0.01,
                                             "initial_cov_yy": 0.01, "initial_cov_aa": 0.01})
    localizer.wait_for_output("map of", 30)
    estimates: list[PoseWithCovarianceStamped] = []
    # The follower listens to the localizer's pose (/pose), nothing else: the robot drives on its estimate.
    drive = _Drive(ros_graph, "follower", "/pose", pose_type="pose_with_covariance", dead_reckoning=True)
    drive.node.create_subscription(PoseWithCovarianceStamped, "/pose", estimates.append, 1000)
    goal = (2.0, 2.5)
    # The localizer's estimate is latched: the follower, started after the localizer's first update, has it at once
    # and takes the path without waiting for the robot to move.
    drive.send([(3.0, 1.0), (3.0, 2.0), goal])                 # 4.1 m
    drive.log("following a path")
    ros_graph.wait_for(lambda: not drive.follower.is_running(), 120, "the follower to reach the end of the path")
    assert drive.follower.stop() == 0, drive.follower.output()
    truth = drive.stop_position()
    estimate = pose_to_xy_yaw(estimates[-1].pose.pose)
    print(f"goal {goal}, truth ({truth[0]:.3f}, {truth[1]:.3f}), estimate ({estimate[0]:.3f}, {estimate[1]:.3f})")
    assert math.dist(truth, goal) < 0.1
    assert "reached the end of the route" in drive.follower.output()
