"""The sim node's topics and services for the vacuum robot (Roomba 560 stand-in)."""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from cleanbot_msgs.msg import DirtSensorReading
from cleanbot_msgs.srv import GetDirtMap, SetSeed, SpreadDirt
from cleanbot_sim import convert
from cleanbot_sim.nodes.sim_common import CameraPublisher, Periodic
from cleanbot_sim.occupancy import occupancy_grid
from cleanbot_sim.vacuum import VacuumSimulation
from cleanbot_tools.grid_messages import dirt_grid_msg, occupancy_grid_msg
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_tools.transforms import planar_transform


class VacuumInterface:
    def __init__(self, node, sim: VacuumSimulation, periods: dict, odom_variance, map_resolution_m: float):
        self.node, self.sim, self._odom_variance = node, sim, odom_variance
        self._periodic = Periodic(periods, start={"dirt": periods["dirt"]})
        send = node.send
        self._odom_pub = node.create_publisher(Odometry, "odom", 20)
        self._tf_pub = node.create_publisher(TFMessage, "/tf", 50)
        self._truth_pub = node.create_publisher(PoseStamped, "ground_truth/pose", 20)
        self._bumper_pub = node.create_publisher(Bool, "bumper", 10)
        # Every count matters to whoever learns from it: a deep history, so a slow reader loses none.
        self._dirt_pub = node.create_publisher(DirtSensorReading, "dirt_sensor", 1000)
        self._scan_pub = node.create_publisher(LaserScan, "scan", qos_profile_sensor_data)
        self._camera = (
            CameraPublisher(node, sim.config.camera, sim.config.frames.optical) if sim.config.camera else None
        )
        node.create_subscription(Twist, "cmd_vel", self._on_cmd_vel, 10)
        node.create_service(Trigger, "~/reset", self._on_reset)
        node.create_service(SetSeed, "~/set_seed", self._on_set_seed)
        node.create_service(SpreadDirt, "~/spread_dirt", self._on_spread_dirt)
        node.create_service(GetDirtMap, "ground_truth/dirt", self._on_ground_truth_dirt)
        send(node.create_publisher(OccupancyGrid, "/map", LATCHED), self._occupancy_msg(map_resolution_m))
        send(node.create_publisher(TFMessage, "/tf_static", LATCHED),
             TFMessage(transforms=sim.config.frames.static_transforms(s_to_stamp(0.0))))
        self._warn_if_start_collides()

    def describe(self) -> str:
        scenario, dirt, k = self.sim.scenario, self.sim.dirt, self.sim.config.camera
        camera = f"camera {k.width}x{k.height} at {1 / self._periodic.periods['camera']:g} Hz" if k else "camera off"
        return (f"scenario '{scenario.name}' (vacuum robot): {len(scenario.walls)} walls, {len(scenario.boxes)} boxes, "
                f"{int(dirt.dirt.sum())} dirt specks on a {dirt.grid.width}x{dirt.grid.height} grid; {camera}")

    def _warn_if_start_collides(self) -> None:
        if self.sim.start_collides:
            self.node.get_logger().warning(f"the start pose {self.sim.pose} of scenario '{self.sim.scenario.name}' "
                                           "touches an obstacle")

    def _occupancy_msg(self, resolution_m: float) -> OccupancyGrid:
        grid, cells = occupancy_grid(self.sim.scenario, resolution_m)
        return occupancy_grid_msg(cells, resolution_m, (grid.origin_x_m, grid.origin_y_m), "map")

    # --- inputs --------------------------------------------------------------------------------
    def _on_cmd_vel(self, msg: Twist) -> None:
        try:
            with self.node.lock:
                self.sim.set_command(msg.linear.x, msg.angular.z)
        except ValueError:
            self.node.get_logger().error(f"ignored /cmd_vel with non-finite values (linear.x={msg.linear.x}, "
                                         f"angular.z={msg.angular.z})")

    def _on_reset(self, _request, response):
        with self.node.lock:
            self.sim.reset()
        self._warn_if_start_collides()
        response.success = True
        response.message = f"reset scenario '{self.sim.scenario.name}' with seed {self.sim.seed}"
        self.node.get_logger().info(response.message)
        return response

    def _on_set_seed(self, request: SetSeed.Request, response: SetSeed.Response):
        if not 0 <= request.seed < 2**31:
            response.success, response.message = False, f"seed must be in [0, 2^31), got {request.seed}"
            return response
        with self.node.lock:
            self.sim.reseed(int(request.seed))
        response.success, response.message = True, f"seed set to {request.seed}"
        return response

    def _on_spread_dirt(self, request: SpreadDirt.Request, response: SpreadDirt.Response):
        try:
            with self.node.lock:
                response.specks_added = self.sim.spread_dirt(request.advance_time_s, request.x_m, request.y_m,
                                                             request.amount)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.node.get_logger().error(f"rejected spread_dirt: {exc}")
            return response
        response.success = True
        response.message = f"added {response.specks_added} specks; {int(self.sim.dirt.dirt.sum())} on the floor"
        return response

    def _on_ground_truth_dirt(self, _request, response):
        with self.node.lock:
            dirt = self.sim.dirt
            response.map = dirt_grid_msg(dirt.grid, dirt.rate_per_s, dirt.dirt, dirt.last_cleaned_s, self.sim.time_s,
                                         0.0, "map")
        return response

    # --- one simulation step -------------------------------------------------------------------
    def step(self) -> None:
        sim, frames, send = self.sim, self.sim.config.frames, self.node.send
        bumped = sim.step()
        t = sim.time_s
        stamp = s_to_stamp(t)
        send(
            self._odom_pub,
            convert.odometry(sim.odom_pose, sim.velocity, t, frames.odom, frames.base, self._odom_variance),
        )
        send(
            self._tf_pub,
            TFMessage(transforms=[planar_transform(sim.odom_pose, s_to_stamp(t), frames.odom, frames.base)]),
        )
        send(self._truth_pub, convert.pose_stamped(sim.pose, t, "map"))
        send(self._bumper_pub, Bool(data=bumped))
        if self._periodic.due("dirt", t):
            reading = DirtSensorReading(count=sim.read_dirt_sensor(), interval_s=float(self._periodic.periods["dirt"]))
            reading.header.stamp, reading.header.frame_id = stamp, frames.base
            send(self._dirt_pub, reading)
        if self._periodic.due("scan", t):
            send(self._scan_pub, convert.laser_scan(sim.scan(), sim.config.scan, self._periodic.periods["scan"], stamp,
                                                    frames.laser))
        if self._camera is not None and self._periodic.due("camera", t):
            self._camera.publish(*self._camera.timed_render(sim.render), stamp)

    def summary(self) -> str:
        sim = self.sim
        camera = self._camera.summary() if self._camera else ""
        return (f"robot drove {sim.distance_m:.2f} m, {sim.bumps} bumper contacts, "
                f"{int(sim.dirt.dirt.sum())} dirt specks left{camera}")

