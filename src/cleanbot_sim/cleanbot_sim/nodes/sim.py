"""sim node: owns the pybullet world and drives simulated time.

Publishes /clock, /odom, /tf (odom -> base_link), /ground_truth/pose, /bumper, /dirt_sensor. Subscribes
/cmd_vel. The node steps the world by 1/rate_hz simulated seconds per step, at real_time_factor times wall
speed (0: as fast as possible); every other node runs with use_sim_time.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from ament_index_python.packages import get_package_share_directory
from cleanbot_msgs.msg import DirtSensorReading
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool
from tf2_msgs.msg import TFMessage

from cleanbot_dirt.cleaning_unit import CleaningUnit
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_sim import convert
from cleanbot_sim.diff_drive import DiffDriveLimits, integrate, limit_velocity
from cleanbot_sim.dirt_world import DirtWorld
from cleanbot_sim.odometry_noise import OdometryNoise, noisy_odometry_step
from cleanbot_sim.scenario import load_scenario
from cleanbot_sim.world import BulletWorld
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare


def scenario_search_dirs(extra: str) -> list[Path]:
    dirs = [Path(extra)] if extra else []
    return dirs + [Path(get_package_share_directory("cleanbot_sim")) / "scenarios"]


class SimNode(Node):
    def __init__(self, **node_options):
        super().__init__("sim", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        name = p("scenario", "apartment", "scenario name (config/scenarios/<name>.yaml) or path of a scenario file")
        scenario_dir = p("scenario_dir", "", "extra folder searched for scenarios before the installed ones")
        self._scenario = load_scenario(name, scenario_search_dirs(scenario_dir))
        self._dt = 1.0 / p("rate_hz", 50.0, "simulation steps per simulated second", (1.0, 2000.0))
        self._rtf = p("real_time_factor", 1.0, "simulated seconds per wall second (0: as fast as possible)", (0.0, 1000.0))
        seed = p("seed", 0, "seed of every random draw of the simulator", (0, 2**31 - 1))
        self._limits = DiffDriveLimits(
            p("max_linear_m_s", 0.5, "top speed", (0.0, 5.0)),
            p("max_angular_rad_s", 4.2, "top turn rate", (0.0, 20.0)),
            p("max_linear_accel_m_s2", 1.0, "acceleration limit", (0.01, 50.0)),
            p("max_angular_accel_rad_s2", 8.0, "angular acceleration limit", (0.01, 100.0)))
        self._noise = OdometryNoise(*(p(f"odom_alpha{i}", 0.0, f"odometry motion-model noise alpha{i}", (0.0, 10.0))
                                      for i in range(1, 5)))
        self._cmd_timeout_s = p("cmd_vel_timeout_s", 0.5, "stop when no /cmd_vel arrived for this long", (0.01, 60.0))
        self._unit = CleaningUnit(p("cleaning_width_m", 0.30, "width of the cleaning unit", (0.01, 2.0)),
                                  p("cleaning_depth_m", 0.05, "depth of the cleaning unit", (0.001, 2.0)),
                                  p("cleaning_offset_m", 0.0, "unit centre ahead of the robot centre", (-1.0, 1.0)))
        p_clean = p("p_clean", 0.8, "probability that the unit removes a speck it passes (Eq. 7.4)", (0.0, 1.0))
        self._sensor_period_s = p("dirt_sensor_period_s", 0.1, "interval of /dirt_sensor readings", (0.001, 60.0))
        self._odom_variance = (p("odom_variance_xy_m2", 1e-4, "x/y variance reported in /odom", (0.0, 1e6)),
                               p("odom_variance_yaw_rad2", 1e-3, "yaw variance reported in /odom", (0.0, 1e6)))
        self._odom_frame = p("odom_frame", "odom", "odometry frame")
        self._base_frame = p("base_frame", "base_link", "robot frame")

        self._rng = np.random.default_rng(seed)
        self._world = BulletWorld(self._scenario)
        self._dirt = DirtWorld.from_scenario(self._scenario, p_clean, self._rng)
        self._dirt.pollute(self._scenario.initial_pollution_h * 3600.0)
        self._pose = tuple(self._scenario.robot_start)
        if self._world.collides(self._pose):
            self.get_logger().warning(f"start pose {self._pose} of scenario '{self._scenario.name}' touches an obstacle")
        self._odom_pose = (0.0, 0.0, 0.0)
        self._velocity = (0.0, 0.0)
        self._command = (0.0, 0.0)
        self._command_time_s = -math.inf
        self._time_s = 0.0
        self._sensor_poses = [self._pose]
        self._next_reading_s = self._sensor_period_s
        self._removed_since_reading = 0
        self._distance_m = 0.0
        self._bumps = 0

        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        self._odom_pub = self.create_publisher(Odometry, "odom", 20)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", 50)
        self._truth_pub = self.create_publisher(PoseStamped, "ground_truth/pose", 20)
        self._bumper_pub = self.create_publisher(Bool, "bumper", 10)
        self._dirt_pub = self.create_publisher(DirtSensorReading, "dirt_sensor", 20)
        self.create_subscription(Twist, "cmd_vel", self._on_cmd_vel, 10)
        period = self._dt / self._rtf if self._rtf > 0 else 1e-4
        self._wall_start = time.monotonic()
        # The simulator is the clock source: its own loop runs on the steady wall clock, never on /clock.
        self.create_timer(period, self._step, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"scenario '{self._scenario.name}': {len(self._scenario.walls)} walls, {len(self._scenario.boxes)} boxes, "
            f"{int(self._dirt.dirt.sum())} dirt specks on a {self._dirt.grid.width}x{self._dirt.grid.height} grid; "
            f"{1 / self._dt:g} Hz, real-time factor {self._rtf:g}")

    def _on_cmd_vel(self, msg: Twist) -> None:
        v, w = msg.linear.x, msg.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):
            self.get_logger().error(f"ignored /cmd_vel with non-finite values (linear.x={v}, angular.z={w})")
            return
        self._command = (v, w)
        self._command_time_s = self._time_s

    def _step(self) -> None:
        dt = self._dt
        command = self._command if self._time_s - self._command_time_s <= self._cmd_timeout_s else (0.0, 0.0)
        velocity = limit_velocity(command, self._velocity, self._limits, dt)
        candidate = integrate(self._pose, velocity[0], velocity[1], dt)
        bumped = self._world.collides(candidate)
        if bumped:
            self._bumps += 1
            velocity = (0.0, 0.0)
            candidate = self._pose
        previous = self._pose
        self._pose, self._velocity = candidate, velocity
        self._time_s += dt
        self._distance_m += math.hypot(candidate[0] - previous[0], candidate[1] - previous[1])
        self._odom_pose = noisy_odometry_step(self._odom_pose, previous, candidate, self._noise, self._rng)
        if candidate != previous:
            self._removed_since_reading += self._dirt.clean([previous, candidate], self._unit)
        self._publish(bumped)

    def _publish(self, bumped: bool) -> None:
        t = self._time_s
        self._clock_pub.publish(Clock(clock=s_to_stamp(t)))
        self._odom_pub.publish(convert.odometry(self._odom_pose, self._velocity, t, self._odom_frame,
                                                self._base_frame, self._odom_variance))
        self._tf_pub.publish(TFMessage(transforms=[convert.transform(self._odom_pose, t, self._odom_frame,
                                                                     self._base_frame)]))
        self._truth_pub.publish(convert.pose_stamped(self._pose, t, "map"))
        self._bumper_pub.publish(Bool(data=bumped))
        if t + 1e-9 >= self._next_reading_s:
            reading = DirtSensorReading(count=self._dirt.sense(self._removed_since_reading),
                                        interval_s=float(self._sensor_period_s))
            reading.header.stamp = s_to_stamp(t)
            reading.header.frame_id = self._base_frame
            self._dirt_pub.publish(reading)
            self._removed_since_reading = 0
            self._next_reading_s += self._sensor_period_s

    def destroy_node(self):
        wall = time.monotonic() - self._wall_start
        self.get_logger().info(
            f"simulated {self._time_s:.1f} s in {wall:.1f} s wall; robot drove {self._distance_m:.2f} m, "
            f"{self._bumps} bumper contacts, {int(self._dirt.dirt.sum())} dirt specks left")
        self._world.close()
        super().destroy_node()


def main(args=None):
    return run_node(SimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
