"""sim node: owns the pybullet world and drives simulated time; stands in for the Roomba driver.

Publishes /clock, odom, /tf (odom -> base_link), /tf_static (sensor frames), ground_truth/pose, bumper,
dirt_sensor, scan, the RGB-D camera (camera/rgb/image_color rgb8, camera/depth/image 32FC1 metres,
camera/rgb/camera_info, camera/depth/camera_info) and /map (latched). Subscribes cmd_vel.
Services: ~/reset, ~/set_seed, ~/spread_dirt, ground_truth/dirt (for evaluation only).
The world advances 1/rate_hz simulated seconds per step, at real_time_factor times wall speed (0: as fast as
possible); every other node runs with use_sim_time.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from ament_index_python.packages import get_package_share_directory
from cleanbot_msgs.msg import DirtSensorReading
from cleanbot_msgs.srv import GetDirtMap, SetSeed, SpreadDirt
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, LaserScan
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from cleanbot_dirt.cleaning_unit import CleaningUnit
from cleanbot_dirt.convert import dirt_grid_msg
from cleanbot_sim import convert
from cleanbot_sim.camera import CameraIntrinsics
from cleanbot_sim.diff_drive import DiffDriveLimits, integrate, limit_velocity
from cleanbot_sim.dirt_world import DirtWorld
from cleanbot_sim.laser import ScanGeometry
from cleanbot_sim.occupancy import occupancy_grid
from cleanbot_sim.odometry_noise import OdometryNoise, noisy_odometry_step
from cleanbot_sim.robot_frames import RobotFrames
from cleanbot_sim.scenario import load_scenario
from cleanbot_sim.world import BulletWorld
from cleanbot_tools.images import camera_info_msg, image_to_msg
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.stamps import s_to_stamp

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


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
        self._seed = p("seed", 0, "seed of every random draw of the simulator", (0, 2**31 - 1))
        self._limits = DiffDriveLimits(
            p("max_linear_m_s", 0.5, "top speed", (0.0, 5.0)),
            p("max_angular_rad_s", 4.2, "top turn rate", (0.0, 20.0)),
            p("max_linear_accel_m_s2", 1.0, "acceleration limit", (0.01, 50.0)),
            p("max_angular_accel_rad_s2", 8.0, "angular acceleration limit", (0.01, 100.0)))
        self._noise = OdometryNoise(*(p(f"odom_alpha{i}", 0.0, f"odometry motion-model noise alpha{i}", (0.0, 10.0))
                                      for i in range(1, 5)))
        self._odom_variance = (p("odom_variance_xy_m2", 1e-4, "x/y variance reported in /odom", (0.0, 1e6)),
                               p("odom_variance_yaw_rad2", 1e-3, "yaw variance reported in /odom", (0.0, 1e6)))
        self._cmd_timeout_s = p("cmd_vel_timeout_s", 0.5, "stop when no /cmd_vel arrived for this long", (0.01, 60.0))
        self._unit = CleaningUnit(p("cleaning_width_m", 0.30, "width of the cleaning unit", (0.01, 2.0)),
                                  p("cleaning_depth_m", 0.05, "depth of the cleaning unit", (0.001, 2.0)),
                                  p("cleaning_offset_m", 0.0, "unit centre ahead of the robot centre", (-1.0, 1.0)))
        self._p_clean = p("p_clean", 0.8, "probability that the unit removes a speck it passes (Eq. 7.4)", (0.0, 1.0))
        self._sensor_period_s = p("dirt_sensor_period_s", 0.1, "interval of /dirt_sensor readings", (0.001, 60.0))
        self._frames = RobotFrames(
            odom=p("odom_frame", "odom", "odometry frame"), base=p("base_frame", "base_link", "robot frame"),
            camera_x_m=p("camera_x_m", 0.12, "camera ahead of the robot centre", (-1.0, 1.0)),
            camera_z_m=p("camera_z_m", 0.30, "camera height above the floor", (0.0, 3.0)),
            camera_pitch_rad=p("camera_pitch_rad", 0.0, "camera tilt, positive looks down", (-1.5, 1.5)),
            laser_z_m=p("laser_z_m", 0.15, "height of the laser's scan plane", (0.0, 3.0)))
        self._scan_period_s = _period(p("scan_rate_hz", 10.0, "laser scans per simulated second (0: off)", (0.0, 1000.0)))
        self._scan = ScanGeometry(p("scan_beams", 360, "beams per scan", (1, 10000)),
                                  math.radians(p("scan_fov_deg", 360.0, "field of view of the scan", (1.0, 360.0))),
                                  p("scan_min_range_m", 0.2, "rays start this far out (outside the robot)", (0.0, 10.0)),
                                  p("scan_max_range_m", 6.0, "maximum range", (0.1, 100.0)),
                                  p("scan_noise_m", 0.01, "standard deviation of the range noise", (0.0, 1.0)))
        self._camera_period_s = _period(p("camera_rate_hz", 0.0, "RGB-D frames per simulated second (0: off)", (0.0, 100.0)))
        self._intrinsics = CameraIntrinsics.from_vertical_fov(
            p("camera_width", 640, "image width in pixels", (8, 4096)),
            p("camera_height", 480, "image height in pixels", (8, 4096)),
            p("camera_fov_y_deg", 45.6, "vertical field of view (Kinect: about 45.6 deg)", (5.0, 170.0)))
        self._near_m = p("camera_near_m", 0.3, "nearest depth the camera measures (Kinect: about 0.5 m)", (0.01, 10.0))
        self._far_m = p("camera_far_m", 8.0, "farthest depth the camera measures", (0.1, 100.0))
        map_resolution = p("map_resolution_m", 0.05, "cell size of the published /map", (0.01, 1.0))

        self._world = BulletWorld(self._scenario, visuals=self._camera_period_s is not None)
        self._map_msg = self._occupancy_msg(map_resolution)
        self._reset_state()
        self._time_s = 0.0
        self._distance_m = 0.0
        self._bumps = 0
        self._frames_rendered = 0
        self._render_s = 0.0

        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        self._odom_pub = self.create_publisher(Odometry, "odom", 20)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", 50)
        self._tf_static_pub = self.create_publisher(TFMessage, "/tf_static", LATCHED)
        self._truth_pub = self.create_publisher(PoseStamped, "ground_truth/pose", 20)
        self._bumper_pub = self.create_publisher(Bool, "bumper", 10)
        self._dirt_pub = self.create_publisher(DirtSensorReading, "dirt_sensor", 20)
        self._scan_pub = self.create_publisher(LaserScan, "scan", qos_profile_sensor_data)
        self._rgb_pub = self.create_publisher(Image, "camera/rgb/image_color", qos_profile_sensor_data)
        self._depth_pub = self.create_publisher(Image, "camera/depth/image", qos_profile_sensor_data)
        self._rgb_info_pub = self.create_publisher(CameraInfo, "camera/rgb/camera_info", qos_profile_sensor_data)
        self._depth_info_pub = self.create_publisher(CameraInfo, "camera/depth/camera_info", qos_profile_sensor_data)
        self._map_pub = self.create_publisher(OccupancyGrid, "/map", LATCHED)
        self.create_subscription(Twist, "cmd_vel", self._on_cmd_vel, 10)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetSeed, "~/set_seed", self._on_set_seed)
        self.create_service(SpreadDirt, "~/spread_dirt", self._on_spread_dirt)
        self.create_service(GetDirtMap, "ground_truth/dirt", self._on_ground_truth_dirt)
        self._map_pub.publish(self._map_msg)
        self._tf_static_pub.publish(TFMessage(transforms=self._frames.static_transforms(s_to_stamp(0.0))))
        period = self._dt / self._rtf if self._rtf > 0 else 1e-4
        self._wall_start = time.monotonic()
        # The simulator is the clock source: its own loop runs on the steady wall clock, never on /clock.
        self.create_timer(period, self._step, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        camera = (f"camera {self._intrinsics.width}x{self._intrinsics.height} at {1 / self._camera_period_s:g} Hz"
                  if self._camera_period_s else "camera off")
        self.get_logger().info(
            f"scenario '{self._scenario.name}': {len(self._scenario.walls)} walls, {len(self._scenario.boxes)} boxes, "
            f"{int(self._dirt.dirt.sum())} dirt specks on a {self._dirt.grid.width}x{self._dirt.grid.height} grid; "
            f"{1 / self._dt:g} Hz, real-time factor {self._rtf:g}, {camera}")

    def _reset_state(self) -> None:
        """Robot back at the scenario's start, odometry at zero, dirt as at start-up (for the current seed)."""
        self._rng = np.random.default_rng(self._seed)
        self._dirt = DirtWorld.from_scenario(self._scenario, self._p_clean, self._rng)
        self._dirt.pollute(self._scenario.initial_pollution_h * 3600.0)
        self._pose = tuple(self._scenario.robot_start)
        if self._world.collides(self._pose):
            self.get_logger().warning(f"start pose {self._pose} of scenario '{self._scenario.name}' touches an obstacle")
        self._world.set_robot_pose(self._pose)
        self._odom_pose = (0.0, 0.0, 0.0)
        self._velocity = (0.0, 0.0)
        self._command = (0.0, 0.0)
        self._command_time_s = -math.inf
        self._removed_since_reading = 0
        now = getattr(self, "_time_s", 0.0)
        self._next = {"dirt": now + self._sensor_period_s, "scan": now, "camera": now}

    def _occupancy_msg(self, resolution_m: float) -> OccupancyGrid:
        grid, cells = occupancy_grid(self._scenario, resolution_m)
        msg = OccupancyGrid()
        msg.header.frame_id = "map"
        msg.info.resolution = float(resolution_m)
        msg.info.width, msg.info.height = grid.width, grid.height
        msg.info.origin.position.x, msg.info.origin.position.y = grid.origin_x_m, grid.origin_y_m
        msg.info.origin.orientation.w = 1.0
        msg.data = cells.ravel().tolist()
        return msg

    # --- inputs --------------------------------------------------------------------------------
    def _on_cmd_vel(self, msg: Twist) -> None:
        v, w = msg.linear.x, msg.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):
            self.get_logger().error(f"ignored /cmd_vel with non-finite values (linear.x={v}, angular.z={w})")
            return
        self._command = (v, w)
        self._command_time_s = self._time_s

    def _on_reset(self, _request, response):
        self._reset_state()
        response.success, response.message = True, f"reset scenario '{self._scenario.name}' with seed {self._seed}"
        self.get_logger().info(response.message)
        return response

    def _on_set_seed(self, request: SetSeed.Request, response: SetSeed.Response):
        if not 0 <= request.seed < 2**31:
            response.success, response.message = False, f"seed must be in [0, 2^31), got {request.seed}"
            return response
        self._seed = int(request.seed)
        self._rng = np.random.default_rng(self._seed)
        self._dirt.rng = self._rng
        response.success, response.message = True, f"seed set to {self._seed}"
        return response

    def _on_spread_dirt(self, request: SpreadDirt.Request, response: SpreadDirt.Response):
        try:
            response.specks_added = self._spread_dirt(request)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(f"rejected spread_dirt: {exc}")
            return response
        response.success = True
        response.message = f"added {response.specks_added} specks; {int(self._dirt.dirt.sum())} on the floor"
        return response

    def _spread_dirt(self, request) -> int:
        if not math.isfinite(request.advance_time_s) or request.advance_time_s < 0:
            raise ValueError(f"advance_time_s must be a non-negative number, got {request.advance_time_s}")
        if not len(request.x_m) == len(request.y_m) == len(request.amount):
            raise ValueError(f"x_m, y_m and amount must have the same length, got {len(request.x_m)}, "
                             f"{len(request.y_m)}, {len(request.amount)}")
        rows, cols = self._dirt.grid.cell_of(np.asarray(request.x_m, float), np.asarray(request.y_m, float))
        outside = ~self._dirt.grid.contains(rows, cols) | ~np.isfinite(np.asarray(request.x_m, float) + request.y_m)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            g = self._dirt.grid
            raise ValueError(f"point ({request.x_m[i]}, {request.y_m[i]}) is outside the dirt map "
                             f"[{g.origin_x_m}, {g.origin_x_m + g.width * g.resolution_m}] x "
                             f"[{g.origin_y_m}, {g.origin_y_m + g.height * g.resolution_m}]")
        added = self._dirt.pollute(request.advance_time_s) if request.advance_time_s > 0 else 0
        if len(rows):
            self._dirt.add(rows, cols, np.asarray(request.amount, np.int64))
        return added + int(np.sum(request.amount))

    def _on_ground_truth_dirt(self, _request, response):
        grid = self._dirt.grid
        response.map = dirt_grid_msg(grid, self._dirt.rate_per_s, self._dirt.dirt, self._dirt.last_cleaned_s,
                                     self._time_s, 0.0, "map")
        return response

    # --- the simulation loop -------------------------------------------------------------------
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
            self._world.set_robot_pose(candidate)
        previous = self._pose
        self._pose, self._velocity = candidate, velocity
        self._time_s += dt
        self._distance_m += math.hypot(candidate[0] - previous[0], candidate[1] - previous[1])
        self._odom_pose = noisy_odometry_step(self._odom_pose, previous, candidate, self._noise, self._rng)
        if candidate != previous:
            self._removed_since_reading += self._dirt.clean([previous, candidate], self._unit, self._time_s)
        self._publish(bumped)

    def _due(self, sensor: str, period_s: float | None) -> bool:
        if period_s is None or self._time_s + 1e-9 < self._next[sensor]:
            return False
        self._next[sensor] += period_s
        return True

    def _publish(self, bumped: bool) -> None:
        t = self._time_s
        stamp = s_to_stamp(t)
        frames = self._frames
        self._clock_pub.publish(Clock(clock=stamp))
        self._odom_pub.publish(convert.odometry(self._odom_pose, self._velocity, t, frames.odom, frames.base,
                                                self._odom_variance))
        self._tf_pub.publish(TFMessage(transforms=[convert.transform(self._odom_pose, t, frames.odom, frames.base)]))
        self._truth_pub.publish(convert.pose_stamped(self._pose, t, "map"))
        self._bumper_pub.publish(Bool(data=bumped))
        if self._due("dirt", self._sensor_period_s):
            reading = DirtSensorReading(count=self._dirt.sense(self._removed_since_reading),
                                        interval_s=float(self._sensor_period_s))
            reading.header.stamp, reading.header.frame_id = stamp, frames.base
            self._dirt_pub.publish(reading)
            self._removed_since_reading = 0
        if self._due("scan", self._scan_period_s):
            self._publish_scan(stamp)
        if self._due("camera", self._camera_period_s):
            self._publish_camera(stamp)

    def _publish_scan(self, stamp) -> None:
        x, y, yaw = self._pose
        starts, ends = self._scan.ray_segments(x, y, self._frames.laser_z_m, yaw)
        ranges = self._scan.ranges_from_hits(self._world.cast_rays(starts, ends), self._rng)
        msg = LaserScan(angle_min=float(self._scan.angle_min), angle_increment=float(self._scan.angle_increment),
                        range_min=float(self._scan.min_range_m), range_max=float(self._scan.max_range_m),
                        scan_time=float(self._scan_period_s), ranges=ranges.tolist())
        msg.angle_max = float(self._scan.angle_min + self._scan.angle_increment * (self._scan.beams - 1))
        msg.header.stamp, msg.header.frame_id = stamp, self._frames.laser
        self._scan_pub.publish(msg)

    def _publish_camera(self, stamp) -> None:
        begin = time.perf_counter()
        rgb, depth = self._world.render(self._intrinsics, self._frames.world_from_optical(self._pose), self._near_m,
                                        self._far_m)
        depth[depth < self._near_m] = np.nan   # closer than the sensor measures: no reading (REP-118)
        self._render_s += time.perf_counter() - begin
        self._frames_rendered += 1
        k, frame = self._intrinsics, self._frames.optical
        info = camera_info_msg(k.width, k.height, k.fx, k.fy, k.cx, k.cy, stamp, frame)
        self._rgb_pub.publish(image_to_msg(rgb, "rgb8", stamp, frame))
        self._depth_pub.publish(image_to_msg(depth, "32FC1", stamp, frame))
        self._rgb_info_pub.publish(info)
        self._depth_info_pub.publish(info)

    def destroy_node(self):
        wall = time.monotonic() - self._wall_start
        camera = (f", {self._frames_rendered} camera frames ({1000 * self._render_s / self._frames_rendered:.0f} ms each)"
                  if self._frames_rendered else "")
        self.get_logger().info(
            f"simulated {self._time_s:.1f} s in {wall:.1f} s wall; robot drove {self._distance_m:.2f} m, "
            f"{self._bumps} bumper contacts, {int(self._dirt.dirt.sum())} dirt specks left{camera}")
        self._world.close()
        super().destroy_node()


def _period(rate_hz: float) -> float | None:
    return 1.0 / rate_hz if rate_hz > 0 else None


def main(args=None):
    return run_node(SimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
