"""path_follower node: drives the robot along a path by cmd_vel, on the pose it is given (path_following module).

Subscribes: pose (geometry_msgs/PoseStamped with pose_type: pose_stamped, or PoseWithCovarianceStamped with
pose_type: pose_with_covariance, as the localizer publishes it; on a robot its estimate, in a test the
simulator's /ground_truth/pose) and path (nav_msgs/Path, reliable and transient local: publish it latched, so that
a plan sent before the follower came up is heard; a volatile publisher does not match).
With dead_reckoning it also subscribes odom (nav_msgs/Odometry) and steers on the last pose moved by the
odometry since that pose's stamp: a localiser's estimate comes only after the robot moved a few centimetres, and
late on a loaded machine, and a robot steered on a stale estimate overshoots (cleanbot_models.odometry_history
looks the odometry up at the estimate's stamp). It subscribes bumper (std_msgs/Bool, true while the bumper is in
contact): a contact on a route makes the robot back off for bumper_backoff_s, then steer on; after
bumps_before_skip contacts on the way to one pose that pose is given up (path_following.BumpRecovery).
Publishes: cmd_vel (geometry_msgs/Twist) and ~/status (std_msgs/String, latched): "<state> <n>", state one of
idle, driving, reached, timed_out, stopped, refused, and n the number of paths heard on `path` so far (a client that
sent its n-th path waits for "reached n").

The route is the waypoints parameter until a path arrives; every path replaces the route at once, mid-drive too:
the robot goes on from where it is towards the new path's first pose it has not reached yet. At the end of a
route the robot stops (a zero Twist). With exit_at_end (the default, for a route given as waypoints) the node then
exits with status 0, or with status 1 when a route takes longer than timeout_s (simulated time from the route's
start); without it the node stays up and waits for the next path, and a timed-out route is given up (stop, error).

Bad input changes nothing and is logged: a path with a non-finite position or in another frame than the poses
(refused, the old route goes on; a path heard before the first pose is checked against that pose's frame),
a pose with NaN (ignored; logged once, counted at exit). An empty path is a stop: the robot stops where it is,
the route is dropped and the node waits for the next path (it does not exit).

With lock_step (for the simulator's lock_step_period_s = 1 / control_rate_hz, on its ground truth) the node answers
poses instead of a timer: one command for the first pose at or after each multiple of the control period, computed
from that pose and timed by the poses' stamps, and the same command again for the same pose re-sent (a zero one
while it has no route). The simulator waits for that answer before it goes on, so the drive is the same however
fast either process runs. A localiser's estimate comes at its own rate: use the timer with it.
"""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from nav_msgs.msg import Odometry, Path
from rclpy.parameter import Parameter
from rclpy.task import Future
from std_msgs.msg import Bool, String

from cleanbot_dirt.path_following import BumpRecovery, FollowerGains, Route, path_points
from cleanbot_models.odometry_history import OdometryHistory, OutOfOrder
from cleanbot_models.odometry_motion_model import move_by_odometry
from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import stamp_to_s

POSE_TYPES = {"pose_stamped": PoseStamped, "pose_with_covariance": PoseWithCovarianceStamped}


class PathFollowerNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("path_follower", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        flat = p("waypoints", Parameter.Type.DOUBLE_ARRAY, "first route as a flat list x0, y0, x1, y1, ... (metres, "
                 "the poses' frame); none (the default): wait for a path")
        flat = list(flat or [])
        if len(flat) % 2 or not all(math.isfinite(v) for v in flat):
            raise UserError(f"parameter 'waypoints' needs an even number of finite values, got {flat}")
        self._gains = FollowerGains(
            p("linear_speed_m_s", 0.3, "cruise speed", (0.01, 2.0)),
            p("angular_gain", 2.5, "turn rate per radian of heading error", (0.1, 20.0)),
            p("max_angular_rad_s", 1.5, "turn rate limit", (0.1, 10.0)),
            p("turn_in_place_rad", 0.5, "heading error above which the robot turns in place", (0.05, math.pi)),
            p("tolerance_m", 0.05, "distance at which a pose of the path counts as reached", (0.005, 1.0)),
        )
        self._timeout_s = p("timeout_s", 300.0, "give a route up after this much (simulated) time from its start",
                            (1.0, 1e6))
        rate = p("control_rate_hz", 20.0, "control loop rate", (1.0, 500.0))
        self._lock_step = p("lock_step", False, "answer the pose at each control period with a command, for a "
                            "simulator in lock-step (its lock_step_period_s = 1 / control_rate_hz), instead of a timer")
        self._exit_at_end = p("exit_at_end", True, "exit at the end of the route (status 0; 1 when it timed out); "
                              "false: stop there and wait for the next path")
        self._odometry = OdometryHistory() if p(
            "dead_reckoning", False, "between two poses, steer on the last one moved by the odometry (topic odom) "
            "since its stamp; for a localiser's estimate") else None
        self._bumps = BumpRecovery(
            p("bumper_backoff_s", 1.0, "on a bumper contact, back off this long (simulated s; 0: no reaction)",
              (0.0, 10.0)),
            p("backoff_speed_m_s", 0.1, "speed of backing off", (0.01, 1.0)),
            p("bumps_before_skip", 3, "contacts on the way to one pose before it is given up", (1, 1000)))
        pose_type = p("pose_type", "pose_stamped", "message type on pose: pose_stamped (geometry_msgs/PoseStamped) "
                      "or pose_with_covariance (geometry_msgs/PoseWithCovarianceStamped, the localizer's)")
        if pose_type not in POSE_TYPES:
            raise UserError(f"parameter 'pose_type' must be one of {', '.join(POSE_TYPES)}, not '{pose_type}'")
        self._period_s = 1.0 / rate
        self._cmd = self.create_publisher(Twist, "cmd_vel", 10)
        # The localizer's estimate is latched (heard at once by a follower that starts later); the simulator's
        # ground truth is a plain stream, which a latched subscription would not match.
        self.create_subscription(POSE_TYPES[pose_type], "pose", self._on_pose,
                                 LATCHED if pose_type == "pose_with_covariance" else 10)
        self.create_subscription(Path, "path", self._on_path_msg, LATCHED)
        self.create_subscription(Bool, "bumper", self._on_bumper, 10)
        if self._odometry is not None:
            self.create_subscription(Odometry, "odom", self._on_odom, 100)
        self._status_pub = self.create_publisher(String, "~/status", LATCHED)
        self._paths_heard = 0
        if not self._lock_step:
            self.create_timer(self._period_s, self._control)
        self._answered_s: float | None = None     # lock-step: the stamp of the pose answered last
        self._answer = Twist()
        self.finished = Future()
        self.exit_code = 0
        self._pose: tuple[float, float, float] | None = None
        self._pose_s = 0.0                         # the pose's stamp
        self._pose_frame: str | None = None
        self._bad_poses = 0
        self._late_odometry = 0
        self._pending: Path | None = None          # a path heard before the first pose
        points = [(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)]
        self._route: Route | None = Route(points) if points else None
        self._route_what = f"{len(points)} waypoints"
        self._route_start_s: float | None = None
        self._route_distance_m = 0.0
        self.get_logger().info(f"{self._route_what} to drive through" if self._route else "waiting for a path")
        self._status("driving" if self._route else "idle")

    # --- inputs --------------------------------------------------------------------------------
    def _on_pose(self, msg) -> None:
        pose = pose_to_xy_yaw(msg.pose if isinstance(msg, PoseStamped) else msg.pose.pose)
        if not all(math.isfinite(v) for v in pose):
            self._bad_poses += 1
            if self._bad_poses == 1:
                self.get_logger().error(f"ignored a pose with NaN or infinite values: {pose} (further ones are "
                                        "ignored silently and counted)")
            return
        if self._pose is not None and self._route is not None:
            self._route_distance_m += math.hypot(pose[0] - self._pose[0], pose[1] - self._pose[1])
        self._pose, self._pose_frame, self._pose_s = pose, msg.header.frame_id, stamp_to_s(msg.header.stamp)
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self._on_path(pending)
        if self._lock_step:
            self._answer_pose(stamp_to_s(msg.header.stamp))

    def _on_odom(self, msg: Odometry) -> None:
        try:
            broken = self._odometry.add(stamp_to_s(msg.header.stamp), pose_to_xy_yaw(msg.pose.pose))
        except OutOfOrder:
            self._late_odometry += 1     # late on a loaded machine: the newer one is already in
            return
        except ValueError as exc:
            self.get_logger().error(f"ignored odometry: {exc}")
            return
        if broken is not None:
            self.get_logger().warning(f"odometry broke off ({broken}): steering on the last pose as it is until "
                                      "the next one")

    def _on_bumper(self, msg: Bool) -> None:
        if not msg.data or self._route is None or self._pose is None:
            return
        now_s = self._now_s()
        fresh = not self._bumps.backing_off(now_s)
        skipped = self._bumps.bumped(now_s, self._route)
        if fresh and self._bumps.backing_off(now_s):
            self.get_logger().warning(f"bumper contact at ({self._pose[0]:.2f}, {self._pose[1]:.2f}) on the way to "
                                      f"pose {self._route.next + 1} of {len(self._route.points)}: backing off")
        if skipped:
            self.get_logger().warning(skipped)

    def _steering_pose(self) -> tuple[float, float, float]:
        """The last pose, moved by the odometry since its stamp with dead_reckoning (module docstring)."""
        if self._odometry is None or self._odometry.latest is None:
            return self._pose
        then = self._odometry.at(self._pose_s)
        return self._pose if then is None else move_by_odometry(self._pose, then, self._odometry.latest[1])

    def _status(self, state: str) -> None:
        self._status_pub.publish(String(data=f"{state} {self._paths_heard}"))

    def _on_path_msg(self, msg: Path) -> None:
        self._paths_heard += 1
        self._on_path(msg)

    def _on_path(self, msg: Path) -> None:
        if self._pose_frame is None:
            self._pending = msg      # its frame can be checked only against a pose's
            self.get_logger().info(f"a path of {len(msg.poses)} poses before the first pose: held until one comes")
            return
        frame = msg.header.frame_id
        if frame != self._pose_frame:
            self.get_logger().error(f"refused a path in frame '{frame}': the poses are in '{self._pose_frame}'; "
                                    "the route stays as it was")
            self._status("refused")
            return
        others = sorted({s.header.frame_id for s in msg.poses} - {"", frame})
        if others:
            self.get_logger().error(f"refused a path in frame '{frame}' with poses in {others}; the route stays as "
                                    "it was")
            self._status("refused")
            return
        try:
            points = path_points([(s.pose.position.x, s.pose.position.y) for s in msg.poses])
        except ValueError as exc:
            self.get_logger().error(f"refused a path: {exc}; the route stays as it was")
            self._status("refused")
            return
        if not points:
            self._route = None
            if not self._lock_step:     # in lock-step the answer to the next pose is the stop
                self._stop()
            self.get_logger().info("an empty path: stopped here and dropped the route; waiting for the next path")
            self._status("stopped")
            return
        replaced = self._route is not None
        self._route, self._route_what = Route(points), f"a path of {len(points)} poses"
        self._route_start_s, self._route_distance_m = None, 0.0
        self._bumps.reset()
        goal = points[-1]
        self.get_logger().info(f"{'replaced the route by' if replaced else 'following'} {self._route_what} to "
                               f"({goal[0]:.2f}, {goal[1]:.2f}) from ({self._pose[0]:.2f}, {self._pose[1]:.2f})")
        self._status("driving")

    # --- control -------------------------------------------------------------------------------
    def _answer_pose(self, stamp_s: float) -> None:
        if self._answered_s is not None and abs(stamp_s - self._answered_s) < 1e-6:
            self._cmd.publish(self._answer)     # the simulator sent the same pose again: the same answer
            return
        if self._answered_s is not None:
            # The first pose at or after the next multiple of the period: the pose the simulator waits at.
            if math.floor((stamp_s + 1e-6) / self._period_s) <= math.floor((self._answered_s + 1e-6) / self._period_s):
                return
        self._answered_s = stamp_s
        self._control(now_s=stamp_s)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _control(self, now_s: float | None = None) -> None:
        if self._pose is None or self.finished.done():
            return
        if self._route is None:
            if self._lock_step:
                self._send(Twist())       # the simulator waits for an answer to every period's pose
            return
        now_s = self._now_s() if now_s is None else now_s
        if self._route_start_s is None:
            self._route_start_s = now_s
            self.get_logger().info(f"driving through {self._route_what} from ({self._pose[0]:.2f}, "
                                   f"{self._pose[1]:.2f})")
        if now_s - self._route_start_s > self._timeout_s:
            self._end_route(False, f"timed out after {self._timeout_s:g} s at pose {self._route.next + 1} of "
                                   f"{len(self._route.points)}", now_s)
            return
        backing_off = self._bumps.command(now_s)
        v, w = backing_off if backing_off is not None else self._route.steer(self._steering_pose(), self._gains)
        if self._route.done:
            self._end_route(True, "reached the end of the route", now_s)
            return
        twist = Twist()
        twist.linear.x, twist.angular.z = v, w
        self._send(twist)

    def _send(self, twist: Twist) -> None:
        self._answer = twist
        self._cmd.publish(twist)

    def _stop(self) -> None:
        """A zero command now (lock-step: also the answer to a pose sent again)."""
        self._send(Twist())

    def _end_route(self, reached: bool, why: str, now_s: float) -> None:
        self._stop()
        route, self._route = self._route, None
        elapsed = now_s - (self._route_start_s if self._route_start_s is not None else now_s)
        goal = route.goal
        error = math.hypot(self._pose[0] - goal[0], self._pose[1] - goal[1])
        contacts = f", {self._bumps.contacts} bumper contacts so far, {self._bumps.skipped} poses given up" \
            if self._bumps.contacts else ""
        summary = (f"{why}: drove {self._route_distance_m:.2f} m in {elapsed:.1f} s (simulated), "
                   f"{route.next} of {len(route.points)} poses, final position error {error * 100:.1f} cm{contacts}")
        if reached:
            self.get_logger().info(summary)
        else:
            self.get_logger().error(summary)
        self._status("reached" if reached else "timed_out")
        if self._exit_at_end:
            self.exit_code = 0 if reached else 1
            self.finished.set_result(self.exit_code)
        else:
            self.get_logger().info("waiting for the next path")

    def destroy_node(self):
        if self._bad_poses:
            self.get_logger().info(f"ignored {self._bad_poses} poses with NaN or infinite values")
        if self._late_odometry:
            self.get_logger().info(f"ignored {self._late_odometry} odometry messages older than the newest")
        super().destroy_node()


def main(args=None):
    return run_node(PathFollowerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
