"""drive_path node: drives the vacuum robot through waypoints by /cmd_vel, then reports and exits.

Subscribes: pose (geometry_msgs/PoseStamped; remap to /ground_truth/pose or a localisation estimate).
Publishes: cmd_vel. Exits with status 0 when the last waypoint is reached, 1 on time-out (simulated time).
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
        self._cmd = self.create_publisher(Twist, "cmd_vel", 10)
        self.create_subscription(PoseStamped, "pose", self._on_pose, 10)
        self.create_timer(1.0 / rate, self._control)
        self.finished = Future()
        self.exit_code = 0
        self._pose = None
        self._start_s = None
        self._start_pose = None
        self._distance_m = 0.0
        self._next = 0

    def _on_pose(self, msg: PoseStamped) -> None:
        pose = pose_to_xy_yaw(msg.pose)
        if self._pose is not None:
            self._distance_m += math.hypot(pose[0] - self._pose[0], pose[1] - self._pose[1])
        else:
            self._start_pose = pose
        self._pose = pose

    def _control(self) -> None:
        if self._pose is None or self.finished.done():
            return
        now_s = self.get_clock().now().nanoseconds * 1e-9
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
        self._cmd.publish(twist)

    def _finish(self, code: int, why: str) -> None:
        self._cmd.publish(Twist())
        elapsed = self.get_clock().now().nanoseconds * 1e-9 - (self._start_s or 0.0)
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
