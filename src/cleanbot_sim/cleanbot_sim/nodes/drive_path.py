"""drive_path node: drives the vacuum robot through waypoints by /cmd_vel, then reports and exits.

Subscribes: pose (geometry_msgs/PoseStamped; remap to /ground_truth/pose or a localisation estimate).
Publishes: cmd_vel. Exits with status 0 when the last waypoint is reached, 1 on time-out (simulated time).

With lock_step (for the simulator's lock_step_period_s = 1 / control_rate_hz) the node answers poses instead of
a timer: one command for the first pose at or after each multiple of the control period, computed from that pose
and timed by the poses' stamps, and the same command again for the same pose re-sent. The simulator waits for
that answer before it goes on, so the drive is the same however fast either process runs.
"""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, Twist
from rclpy.task import Future

from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_sim.path_following import FollowerGains, follow_command
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.stamps import stamp_to_s


class DrivePathNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("drive_path", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        flat = p("waypoints", [1.0, 1.0], "waypoints as a flat list x0, y0, x1, y1, ... (metres, pose frame)")
        if len(flat) < 2 or len(flat) % 2 or not all(math.isfinite(v) for v in flat):
            raise UserError(f"parameter 'waypoints' needs an even number of finite values, got {list(flat)}")
        self._waypoints = [(float(flat[i]), float(flat[i + 1])) for i in range(0, len(flat), 2)]
        self._gains = FollowerGains(
            p("linear_speed_m_s", 0.3, "cruise speed", (0.01, 2.0)),
            p("angular_gain", 2.5, "turn rate per radian of heading error", (0.1, 20.0)),
            p("max_angular_rad_s", 1.5, "turn rate limit", (0.1, 10.0)),
            p("turn_in_place_rad", 0.5, "heading error above which the robot turns in place", (0.05, math.pi)),
            p("tolerance_m", 0.05, "distance at which a waypoint counts as reached", (0.005, 1.0)),
        )
        self._timeout_s = p("timeout_s", 300.0, "give up after this much (simulated) time", (1.0, 1e6))
        rate = p("control_rate_hz", 20.0, "control loop rate", (1.0, 500.0))
        self._lock_step = p("lock_step", False, "answer the pose at each control period with a command, for a "
                            "simulator in lock-step (its lock_step_period_s = 1 / control_rate_hz), instead of a timer")
        self._period_s = 1.0 / rate
        self._cmd = self.create_publisher(Twist, "cmd_vel", 10)
        self.create_subscription(PoseStamped, "pose", self._on_pose, 10)
        if not self._lock_step:
            self.create_timer(self._period_s, self._control)
        self._answered_s: float | None = None     # lock-step: the stamp of the pose answered last
        self._answer = Twist()
        self.finished = Future()
        self.exit_code = 0
        self._pose = None
        self._start_s = None
        self._start_pose = None
        self._distance_m = 0.0
        self._next = 0

    def _on_pose(self, msg: PoseStamped) -> None:
        pose = pose_to_xy_yaw(msg.pose)
        if not all(math.isfinite(v) for v in pose):
            self.get_logger().error(f"ignored a pose with NaN or infinite values: {pose}")
            return
        if self._pose is not None:
            self._distance_m += math.hypot(pose[0] - self._pose[0], pose[1] - self._pose[1])
        else:
            self._start_pose = pose
        self._pose = pose
        if self._lock_step:
            self._answer_pose(stamp_to_s(msg.header.stamp))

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
        now_s = self._now_s() if now_s is None else now_s
        if self._start_s is None:
            self._start_s = now_s
            self.get_logger().info(f"driving through {len(self._waypoints)} waypoints from "
                                   f"({self._pose[0]:.2f}, {self._pose[1]:.2f})")
        if now_s - self._start_s > self._timeout_s:
            self._finish(
                1, f"timed out after {self._timeout_s:g} s at waypoint {self._next + 1} of {len(self._waypoints)}"
            )
            return
        v, w, reached = follow_command(self._pose, self._waypoints[self._next], self._gains)
        if reached:
            self._next += 1
            if self._next == len(self._waypoints):
                self._finish(0, "reached the last waypoint")
                return
            v, w, _ = follow_command(self._pose, self._waypoints[self._next], self._gains)
        twist = Twist()
        twist.linear.x, twist.angular.z = v, w
        self._answer = twist
        self._cmd.publish(twist)

    def _finish(self, code: int, why: str) -> None:
        self._answer = Twist()
        self._cmd.publish(self._answer)
        now_s = self._answered_s if self._lock_step else self._now_s()
        elapsed = now_s - (self._start_s or 0.0)
        goal = self._waypoints[min(self._next, len(self._waypoints) - 1)]
        error = math.hypot(self._pose[0] - goal[0], self._pose[1] - goal[1])
        self.get_logger().info(
            f"{why}: drove {self._distance_m:.2f} m in {elapsed:.1f} s (simulated), "
            f"{self._next} of {len(self._waypoints)} waypoints, final position error {error * 100:.1f} cm"
        )
        self.exit_code = code
        self.finished.set_result(code)


def main(args=None):
    return run_node(DrivePathNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
