"""sim node: owns the simulated world and drives simulated time; stands in for the Roomba driver.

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
from cleanbot_sim.diff_drive import DiffDriveLimits
from cleanbot_sim.laser import ScanGeometry
from cleanbot_sim.occupancy import occupancy_grid
from cleanbot_sim.odometry_noise import OdometryNoise
from cleanbot_sim.robot_frames import RobotFrames
from cleanbot_sim.scenario import load_scenario
from cleanbot_sim.vacuum import VacuumConfig, VacuumSimulation
from cleanbot_tools.images import camera_info_msg, image_to_msg
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.stamps import s_to_stamp

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def scenario_search_dirs(extra: str) -> list[Path]:
    dirs = [Path(extra)] if extra else []
    return dirs + [Path(get_package_share_directory("cleanbot_sim")) / "scenarios"]


def declare_vacuum_config(node: Node) -> VacuumConfig:
    """The simulated robot's parameters (shared by the sim node and the bag recorder)."""
    p = lambda *a, **k: declare(node, *a, **k)  # noqa: E731
    camera_on = p("camera_rate_hz", 0.0, "RGB-D frames per simulated second (0: off)", (0.0, 100.0)) > 0
    intrinsics = CameraIntrinsics.from_vertical_fov(
        p("camera_width", 640, "image width in pixels", (8, 4096)),
        p("camera_height", 480, "image height in pixels", (8, 4096)),
        p("camera_fov_y_deg", 45.6, "vertical field of view (Kinect: about 45.6 deg)", (5.0, 170.0)))
    return VacuumConfig(
        rate_hz=p("rate_hz", 50.0, "simulation steps per simulated second", (1.0, 2000.0)),
        limits=DiffDriveLimits(p("max_linear_m_s", 0.5, "top speed", (0.0, 5.0)),
                               p("max_angular_rad_s", 4.2, "top turn rate", (0.0, 20.0)),
                               p("max_linear_accel_m_s2", 1.0, "acceleration limit", (0.01, 50.0)),
                               p("max_angular_accel_rad_s2", 8.0, "angular acceleration limit", (0.01, 100.0))),
        odometry_noise=OdometryNoise(*(p(f"odom_alpha{i}", 0.0, f"odometry motion-model noise alpha{i}", (0.0, 10.0))
                                       for i in range(1, 5))),
        cmd_timeout_s=p("cmd_vel_timeout_s", 0.5, "stop when no /cmd_vel arrived for this long", (0.01, 60.0)),
        cleaning_unit=CleaningUnit(p("cleaning_width_m", 0.30, "width of the cleaning unit", (0.01, 2.0)),
                                   p("cleaning_depth_m", 0.05, "depth of the cleaning unit", (0.001, 2.0)),
                                   p("cleaning_offset_m", 0.0, "unit centre ahead of the robot centre", (-1.0, 1.0))),
        p_clean=p("p_clean", 0.8, "probability that the unit removes a speck it passes (Eq. 7.4)", (0.0, 1.0)),
        frames=RobotFrames(odom=p("odom_frame", "odom", "odometry frame"),
                           base=p("base_frame", "base_link", "robot frame"),
                           camera_x_m=p("camera_x_m", 0.12, "camera ahead of the robot centre", (-1.0, 1.0)),
                           camera_z_m=p("camera_z_m", 0.30, "camera height above the floor", (0.0, 3.0)),
                           camera_pitch_rad=p("camera_pitch_rad", 0.0, "camera tilt, positive looks down", (-1.5, 1.5)),
                           laser_z_m=p("laser_z_m", 0.15, "height of the laser's scan plane", (0.0, 3.0))),
        scan=ScanGeometry(p("scan_beams", 360, "beams per scan", (1, 10000)),
                          math.radians(p("scan_fov_deg", 360.0, "field of view of the scan", (1.0, 360.0))),
                          p("scan_min_range_m", 0.2, "rays start this far out (outside the robot)", (0.0, 10.0)),
                          p("scan_max_range_m", 6.0, "maximum range", (0.1, 100.0)),
                          p("scan_noise_m", 0.01, "standard deviation of the range noise", (0.0, 1.0))),
        camera=intrinsics if camera_on else None,
        camera_near_m=p("camera_near_m", 0.3, "nearest depth the camera measures (Kinect: about 0.5 m)", (0.01, 10.0)),
        camera_far_m=p("camera_far_m", 8.0, "farthest depth the camera measures", (0.1, 100.0)))


class SimNode(Node):
    def __init__(self, **node_options):
        super().__init__("sim", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        name = p("scenario", "apartment", "scenario name (config/scenarios/<name>.yaml) or path of a scenario file")
        scenario_dir = p("scenario_dir", "", "extra folder searched for scenarios before the installed ones")
        scenario = load_scenario(name, scenario_search_dirs(scenario_dir))
        self._rtf = p("real_time_factor", 1.0, "simulated seconds per wall second (0: as fast as possible)", (0.0, 1000.0))
        seed = p("seed", 0, "seed of every random draw of the simulator", (0, 2**31 - 1))
        self._odom_variance = (p("odom_variance_xy_m2", 1e-4, "x/y variance reported in /odom", (0.0, 1e6)),
                               p("odom_variance_yaw_rad2", 1e-3, "yaw variance reported in /odom", (0.0, 1e6)))
        self._periods = {
            "dirt": p("dirt_sensor_period_s", 0.1, "interval of /dirt_sensor readings", (0.001, 60.0)),
            "scan": _period(p("scan_rate_hz", 10.0, "laser scans per simulated second (0: off)", (0.0, 1000.0))),
        }
        config = declare_vacuum_config(self)
        self._periods["camera"] = _period(self.get_parameter("camera_rate_hz").value)
        map_resolution = p("map_resolution_m", 0.05, "cell size of the published /map", (0.01, 1.0))

        self._sim = VacuumSimulation(scenario, config, seed)
        self._warn_if_start_collides()
        self._next = {sensor: self._periods["dirt"] if sensor == "dirt" else 0.0 for sensor in self._periods}
        self._frames_rendered, self._render_s = 0, 0.0
        self._published: dict[str, int] = {}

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
        self._send(self._map_pub, self._occupancy_msg(scenario, map_resolution))
        self._send(self._tf_static_pub, TFMessage(transforms=config.frames.static_transforms(s_to_stamp(0.0))))
        period = self._sim.dt / self._rtf if self._rtf > 0 else 1e-4
        self._wall_start = time.monotonic()
        # The simulator is the clock source: its own loop runs on the steady wall clock, never on /clock.
        self.create_timer(period, self._step, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        k = config.camera
        camera = f"camera {k.width}x{k.height} at {1 / self._periods['camera']:g} Hz" if k else "camera off"
        dirt = self._sim.dirt
        self.get_logger().info(
            f"scenario '{scenario.name}': {len(scenario.walls)} walls, {len(scenario.boxes)} boxes, "
            f"{int(dirt.dirt.sum())} dirt specks on a {dirt.grid.width}x{dirt.grid.height} grid; "
            f"{config.rate_hz:g} Hz, real-time factor {self._rtf:g}, {camera}")

    def _warn_if_start_collides(self) -> None:
        if self._sim.start_collides:
            self.get_logger().warning(f"the start pose {self._sim.pose} of scenario '{self._sim.scenario.name}' "
                                      "touches an obstacle")

    @staticmethod
    def _occupancy_msg(scenario, resolution_m: float) -> OccupancyGrid:
        grid, cells = occupancy_grid(scenario, resolution_m)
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
        try:
            self._sim.set_command(msg.linear.x, msg.angular.z)
        except ValueError:
            self.get_logger().error(f"ignored /cmd_vel with non-finite values (linear.x={msg.linear.x}, "
                                    f"angular.z={msg.angular.z})")

    def _on_reset(self, _request, response):
        self._sim.reset()
        self._warn_if_start_collides()
        response.success = True
        response.message = f"reset scenario '{self._sim.scenario.name}' with seed {self._sim.seed}"
        self.get_logger().info(response.message)
        return response

    def _on_set_seed(self, request: SetSeed.Request, response: SetSeed.Response):
        if not 0 <= request.seed < 2**31:
            response.success, response.message = False, f"seed must be in [0, 2^31), got {request.seed}"
            return response
        self._sim.reseed(int(request.seed))
        response.success, response.message = True, f"seed set to {request.seed}"
        return response

    def _on_spread_dirt(self, request: SpreadDirt.Request, response: SpreadDirt.Response):
        try:
            response.specks_added = self._sim.spread_dirt(request.advance_time_s, request.x_m, request.y_m,
                                                          request.amount)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(f"rejected spread_dirt: {exc}")
            return response
        response.success = True
        response.message = f"added {response.specks_added} specks; {int(self._sim.dirt.dirt.sum())} on the floor"
        return response

    def _on_ground_truth_dirt(self, _request, response):
        dirt = self._sim.dirt
        response.map = dirt_grid_msg(dirt.grid, dirt.rate_per_s, dirt.dirt, dirt.last_cleaned_s, self._sim.time_s,
                                     0.0, "map")
        return response

    # --- the simulation loop -------------------------------------------------------------------
    def _step(self) -> None:
        bumped = self._sim.step()
        sim, frames = self._sim, self._sim.config.frames
        t = sim.time_s
        stamp = s_to_stamp(t)
        self._send(self._clock_pub, Clock(clock=stamp))
        self._send(self._odom_pub, convert.odometry(sim.odom_pose, sim.velocity, t, frames.odom, frames.base,
                                                self._odom_variance))
        self._send(self._tf_pub, TFMessage(transforms=[convert.transform(sim.odom_pose, t, frames.odom, frames.base)]))
        self._send(self._truth_pub, convert.pose_stamped(sim.pose, t, "map"))
        self._send(self._bumper_pub, Bool(data=bumped))
        if self._due("dirt"):
            reading = DirtSensorReading(count=sim.read_dirt_sensor(), interval_s=float(self._periods["dirt"]))
            reading.header.stamp, reading.header.frame_id = stamp, frames.base
            self._send(self._dirt_pub, reading)
        if self._due("scan"):
            self._send(self._scan_pub, convert.laser_scan(sim.scan(), sim.config.scan, self._periods["scan"], stamp,
                                                      frames.laser))
        if self._due("camera"):
            self._publish_camera(stamp)

    def _send(self, publisher, message) -> None:
        publisher.publish(message)
        self._published[publisher.topic_name] = self._published.get(publisher.topic_name, 0) + 1

    def _due(self, sensor: str) -> bool:
        period = self._periods[sensor]
        if period is None or self._sim.time_s + 1e-9 < self._next[sensor]:
            return False
        self._next[sensor] += period
        return True

    def _publish_camera(self, stamp) -> None:
        begin = time.perf_counter()
        rgb, depth = self._sim.render()
        self._render_s += time.perf_counter() - begin
        self._frames_rendered += 1
        k, frame = self._sim.config.camera, self._sim.config.frames.optical
        info = camera_info_msg(k.width, k.height, k.fx, k.fy, k.cx, k.cy, stamp, frame)
        self._send(self._rgb_pub, image_to_msg(rgb, "rgb8", stamp, frame))
        self._send(self._depth_pub, image_to_msg(depth, "32FC1", stamp, frame))
        self._send(self._rgb_info_pub, info)
        self._send(self._depth_info_pub, info)

    def destroy_node(self):
        sim = self._sim
        wall = time.monotonic() - self._wall_start
        camera = (f", {self._frames_rendered} camera frames ({1000 * self._render_s / self._frames_rendered:.0f} ms each)"
                  if self._frames_rendered else "")
        self.get_logger().info(
            f"simulated {sim.time_s:.1f} s in {wall:.1f} s wall; robot drove {sim.distance_m:.2f} m, "
            f"{sim.bumps} bumper contacts, {int(sim.dirt.dirt.sum())} dirt specks left{camera}")
        published = ", ".join(f"{topic} {count}" for topic, count in sorted(self._published.items()))
        self.get_logger().info(f"published: {published}")
        sim.close()
        super().destroy_node()


def _period(rate_hz: float) -> float | None:
    return 1.0 / rate_hz if rate_hz > 0 else None


def main(args=None):
    return run_node(SimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
