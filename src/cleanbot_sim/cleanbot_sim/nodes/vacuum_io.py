"""The sim node's topics and services for the vacuum robot (Roomba 560 stand-in).

Lock-step with the controller (lock_step_period_s > 0), as the bag player locks to the SLAM frontend: the
simulation stops at its start and at the first step at or after each multiple of the period, and goes on only
when a command has arrived on cmd_vel after that step's pose was published (cleanbot_dirt's path_follower with
lock_step: true sends exactly one per such pose). So every command acts from the same simulation step whatever the
machine's load or the real-time factor, and a run is the same for the same seed. Until the first command, the
simulator publishes the start pose and /clock again every half second (a controller that came up late gets them);
after it, a wait longer than lock_step_timeout_s is logged and the simulation goes on.

Between traversals (thesis Sec. 6.3, 7.3): ~/spread_dirt with advance_time_s lets that much simulated time pass at
once (the clock jumps, the floor gets dirty by Eq. 6.1, the robot stands); ~/reset puts the robot back at its start
with the scenario's dirt and the p_clean in force then (a run-time change of the p_clean parameter applies here).
"""
from __future__ import annotations

import math
import time

import numpy as np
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
from cleanbot_sim.occupancy import robot_map
from cleanbot_sim.vacuum import VacuumSimulation
from cleanbot_tools.grid_messages import dirt_grid_msg, occupancy_grid_msg
from cleanbot_tools.qos import GROUND_TRUTH_POSE, LATCHED
from cleanbot_tools.stamps import s_to_stamp
from cleanbot_tools.transforms import matrix_transform, planar_matrix, planar_transform

# Every pose and dirt count matters to whoever learns from them (dirt_map pairs each reading with the poses of its
# interval): a deep history, so a reader that falls behind for a while, under load or at a high real-time factor,
# loses none. A reliable writer drops what falls out of its history before every reader has it.
LEARNING_QUEUE_DEPTH = 5000


REPUBLISH_WHILE_LOCKED_S = 0.5


def lock_step_tick(stamp_s: float, period_s: float) -> int:
    """The multiple of the lock-step period a stamp has reached; 1 us of slack for sums of dt and ns stamps (the
    same rule as path_follower's, so both stop at the same poses)."""
    return math.floor((stamp_s + 1e-6) / period_s)


class VacuumInterface:
    def __init__(self, node, sim: VacuumSimulation, periods: dict, odom_variance, map_resolution_m: float,
                 publish_map_to_odom: bool = False, lock_step_period_s: float = 0.0,
                 lock_step_timeout_s: float = 10.0):
        self.node, self.sim, self._odom_variance = node, sim, odom_variance
        # map -> odom is what localisation or SLAM publishes; for the simulator alone it can come from the truth.
        self._map_to_odom = publish_map_to_odom
        # The schedules start at the world's time (a resumed world's clock does not start at zero).
        start = {name: sim.time_s for name in periods}
        self._periodic = Periodic(periods, start={**start, "dirt": sim.time_s + periods["dirt"]})
        self._lock_period_s, self._lock_timeout_s = lock_step_period_s, lock_step_timeout_s
        self._awaiting_command = lock_step_period_s > 0     # the start is the first stop of a lock-step
        self._command_arrived = False
        self._commanded_once = False
        self._awaiting_since = time.monotonic()
        self._last_republish = -math.inf
        self._lock_waits_too_long = 0
        self._next_wait_log = self._awaiting_since + 10.0
        send = node.send
        self._odom_pub = node.create_publisher(Odometry, "odom", LEARNING_QUEUE_DEPTH)
        self._tf_pub = node.create_publisher(TFMessage, "/tf", 50)
        self._truth_pub = node.create_publisher(PoseStamped, "ground_truth/pose", GROUND_TRUTH_POSE)
        self._bumper_pub = node.create_publisher(Bool, "bumper", 10)
        self._dirt_pub = node.create_publisher(DirtSensorReading, "dirt_sensor", LEARNING_QUEUE_DEPTH)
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
        # Where a planner sends the robot home to; on a real robot it would be a parameter of the planner.
        send(node.create_publisher(PoseStamped, "dock_pose", LATCHED),
             convert.pose_stamped(sim.dock, sim.time_s, "map"))
        if sim.dock_collides:
            node.get_logger().warning(f"the dock {sim.dock} of scenario '{sim.scenario.name}': the robot there "
                                      "touches an obstacle")
        self._warn_if_start_collides()

    def describe(self) -> str:
        scenario, dirt, k = self.sim.scenario, self.sim.dirt, self.sim.config.camera
        camera = f"camera {k.width}x{k.height} at {1 / self._periodic.periods['camera']:g} Hz" if k else "camera off"
        source = "scenario's" if self.sim.config.p_clean is None else "parameter"
        dock = ", ".join(f"{v:.2f}" for v in self.sim.dock)
        specks = int(self.sim.floor_dirt().sum())
        return (f"scenario '{scenario.name}' (vacuum robot): {len(scenario.walls)} walls, {len(scenario.boxes)} boxes, "
                f"{specks} dirt specks on a {dirt.grid.width}x{dirt.grid.height} grid, p_clean "
                f"{dirt.p_clean:g} ({source}), dock at ({dock}); {camera}")

    def _warn_if_start_collides(self) -> None:
        if self.sim.start_collides:
            self.node.get_logger().warning(f"the start pose {self.sim.pose} of scenario '{self.sim.scenario.name}' "
                                           "touches an obstacle")

    def _occupancy_msg(self, resolution_m: float) -> OccupancyGrid:
        grid, cells = robot_map(self.sim.scenario, resolution_m)      # a recorded map keeps its own resolution
        return occupancy_grid_msg(cells, grid.resolution_m, (grid.origin_x_m, grid.origin_y_m), "map")

    # --- inputs --------------------------------------------------------------------------------
    def _on_cmd_vel(self, msg: Twist) -> None:
        try:
            with self.node.lock:
                self.sim.set_command(msg.linear.x, msg.angular.z)
        except ValueError:
            self.node.get_logger().error(f"ignored /cmd_vel with non-finite values (linear.x={msg.linear.x}, "
                                         f"angular.z={msg.angular.z})")
            return
        if self._awaiting_command:
            self._command_arrived = True

    # --- lock-step with the controller (module docstring) ----------------------------------------
    def ready_to_step(self) -> bool:
        if not self._awaiting_command:
            return True
        now = time.monotonic()
        if self._command_arrived:
            self._awaiting_command, self._commanded_once = False, True
            return True
        if self._commanded_once and now - self._awaiting_since > self._lock_timeout_s:
            self._lock_waits_too_long += 1
            if self._lock_waits_too_long in (1, 10, 100, 1000):
                self.node.get_logger().warning(
                    f"lock-step: no command on cmd_vel within {self._lock_timeout_s:g} s of the pose at "
                    f"{self.sim.time_s:.2f} s ({self._lock_waits_too_long} such waits); going on without one")
            self._awaiting_command = False
            return True
        if not self._commanded_once and now >= self._next_wait_log:
            self._next_wait_log = now + 10.0
            self.node.get_logger().info(f"lock-step: waiting for a first command on cmd_vel at {self.sim.time_s:.2f} s")
        # Before the first command only: a controller that subscribed late missed the pose. Later every pose reaches
        # it (reliable), and a pose sent twice could be answered twice, the second answer taken for the next stop's.
        if not self._commanded_once and now - self._last_republish >= REPUBLISH_WHILE_LOCKED_S:
            self._last_republish = now
            # Only what the controller answers, and the clock: /tf must not see one stamp twice.
            self.node.send(self._truth_pub, convert.pose_stamped(self.sim.pose, self.sim.time_s, "map"))
            self.node.publish_clock()
        return False

    def _arm_lock_step(self, previous_s: float, now_s: float) -> None:
        """After a step: stop when it reached the next multiple of the period (tolerating float sums of dt)."""
        if self._lock_period_s <= 0:
            return
        if lock_step_tick(now_s, self._lock_period_s) > lock_step_tick(previous_s, self._lock_period_s):
            self._awaiting_command, self._command_arrived = True, False
            self._awaiting_since = self._last_republish = time.monotonic()

    def _on_reset(self, _request, response):
        with self.node.lock:
            self.sim.reset()
        self._warn_if_start_collides()
        response.success = True
        response.message = (f"reset scenario '{self.sim.scenario.name}' with seed {self.sim.seed}, p_clean "
                            f"{self.sim.dirt.p_clean:g}")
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
        with self.node.lock:
            on_floor = int(self.sim.floor_dirt().sum())
        response.message = f"added {response.specks_added} specks; {on_floor} on the floor"
        if request.advance_time_s > 0:
            response.message += f"; the clock jumped {request.advance_time_s:g} s to {self.sim.time_s:.1f} s"
        return response

    def _on_ground_truth_dirt(self, _request, response):
        with self.node.lock:
            dirt = self.sim.dirt
            response.map = dirt_grid_msg(dirt.grid, dirt.rate_per_s, self.sim.floor_dirt(), dirt.last_cleaned_s,
                                         self.sim.time_s, 0.0, "map")
        return response

    # --- one simulation step -------------------------------------------------------------------
    def step(self) -> None:
        sim, frames, send = self.sim, self.sim.config.frames, self.node.send
        previous_s = sim.time_s
        bumped = sim.step()
        t = sim.time_s
        stamp = s_to_stamp(t)
        self._publish_state()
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
        self._arm_lock_step(previous_s, t)

    def _publish_state(self) -> None:
        """odom, /tf and the ground-truth pose of the current instant."""
        sim, frames, send = self.sim, self.sim.config.frames, self.node.send
        t = sim.time_s
        stamp = s_to_stamp(t)
        send(
            self._odom_pub,
            convert.odometry(sim.odom_pose, sim.velocity, t, frames.odom, frames.base, self._odom_variance),
        )
        transforms = [planar_transform(sim.odom_pose, stamp, frames.odom, frames.base)]
        if self._map_to_odom:
            # map -> odom = (map -> base_link from the truth) * (odom -> base_link from odometry)^-1
            map_from_odom = planar_matrix(*sim.pose) @ np.linalg.inv(planar_matrix(*sim.odom_pose))
            transforms.append(matrix_transform(map_from_odom, stamp, "map", frames.odom))
        send(self._tf_pub, TFMessage(transforms=transforms))
        send(self._truth_pub, convert.pose_stamped(sim.pose, t, "map"))

    def summary(self) -> str:
        sim = self.sim
        camera = self._camera.summary() if self._camera else ""
        return (f"robot drove {sim.distance_m:.2f} m, {sim.bumps} bumper contacts, "
                f"{int(sim.floor_dirt().sum())} dirt specks left{camera}")

