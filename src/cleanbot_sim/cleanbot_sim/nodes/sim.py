"""sim node: owns the simulated world and drives simulated time; stands in for the Roomba and PR2 drivers.

The scenario decides the robot. Vacuum robot (apartment scenarios): /clock, odom, /tf (odom -> base_link),
/tf_static, ground_truth/pose, bumper, dirt_sensor, scan, the RGB-D camera (camera/rgb/image_color rgb8,
camera/depth/image 32FC1 metres, camera/rgb/camera_info, camera/depth/camera_info), /map and dock_pose (the
scenario's dock, PoseStamped in map; both latched); cmd_vel in;
services ~/reset, ~/set_seed, ~/spread_dirt, ground_truth/dirt (for evaluation only). PR2 (table, objects):
/clock, /joint_states, the head camera on the same camera topics, the action arm_controller/execute_trajectory,
the topic arm_controller/command, the service ~/scan_object and, with a table, ground_truth/table_paint (the
table's true paint as an OccupancyGrid in map, latched; for evaluation only). The world advances 1/rate_hz
simulated seconds per step, at real_time_factor times wall speed (0: as fast as possible); every other node runs
with use_sim_time.

Parameters are read once at start (read-only), except those the node applies at run time: real_time_factor, and
for the vacuum robot its speed and acceleration limits and p_clean (from the next ~/reset on). p_clean -1 (the
default) takes the scenario's dirt.p_clean (0.8 where it gives none); a value in [0, 1] overrides it.
publish_map_to_odom puts map -> odom from the ground truth on /tf, for the simulator alone (without localisation
or SLAM, which publish map -> odom themselves).
world_state_file carries the vacuum robot's world from one run to the next (world_state.py): loaded at start when
it exists, saved at exit, so that a dirt map can learn across runs.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import replace
from pathlib import Path

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rosgraph_msgs.msg import Clock

from cleanbot_models.cleaning_unit import CleaningUnit
from cleanbot_models.odometry_motion_model import OdometryMotionModel
from cleanbot_models.scenario import find_scenario
from cleanbot_sim.camera import CameraIntrinsics
from cleanbot_sim.diff_drive import DiffDriveLimits
from cleanbot_sim.laser import ScanGeometry
from cleanbot_sim.manipulation import ManipulationConfig, ManipulationSimulation
from cleanbot_sim.robot_frames import RobotFrames
from cleanbot_sim.vacuum import VacuumConfig, VacuumSimulation
from cleanbot_sim.world_state import resume_world_state, save_world_state
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare, on_parameters_set
from cleanbot_tools.stamps import s_to_stamp

# The vacuum robot's limits that a SetParameters request may change while it drives (DiffDriveLimits fields).
_LIMITS = ("max_linear_m_s", "max_angular_rad_s", "max_linear_accel_m_s2", "max_angular_accel_rad_s2")
# p_clean's value for "the scenario's".
SCENARIO_P_CLEAN = -1.0


def _p_clean(value) -> float | None:
    """The p_clean parameter as VacuumConfig takes it (None: the scenario's); a ValueError says what is wrong."""
    if value == SCENARIO_P_CLEAN:
        return None
    if not 0.0 <= value <= 1.0:   # NaN too
        raise ValueError(f"p_clean = {value} is not a probability in [0, 1] (or -1: the scenario's dirt.p_clean)")
    return float(value)


def _subscriber_counts(text: str) -> list[tuple[str, int]]:
    """'dirt_sensor ground_truth/pose:2' -> [('dirt_sensor', 1), ('ground_truth/pose', 2)]."""
    counts = []
    for item in text.split():
        topic, _, count = item.partition(":")
        if not topic or (count and not count.isdigit()):
            raise UserError(f"parameter 'wait_for_subscribers': expected 'topic' or 'topic:count', got '{item}'")
        counts.append((topic, int(count or 1)))
    return counts


def _period(rate_hz: float) -> float | None:
    return 1.0 / rate_hz if rate_hz > 0 else None


class SimNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("sim", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        name = p("scenario", "apartment", "scenario name (config/scenarios/<name>.yaml) or path of a scenario file")
        scenario_dir = p("scenario_dir", "", "extra folder searched for scenarios before the installed ones")
        scenario = find_scenario(name, [scenario_dir])
        self._rtf = p(
            "real_time_factor", 1.0, "simulated seconds per wall second (0: as fast as possible); may be set at run "
            "time", (0.0, 1000.0), dynamic=True
        )
        seed = p("seed", 0, "seed of every random draw of the simulator", (0, 2**31 - 1))
        rate_hz = p("rate_hz", 50.0, "simulation steps per simulated second", (1.0, 2000.0))
        camera_period = _period(p("camera_rate_hz", 0.0, "RGB-D frames per simulated second (0: off)", (0.0, 100.0)))
        intrinsics = CameraIntrinsics.from_vertical_fov(
            p("camera_width", 640, "image width in pixels", (8, 4096)),
            p("camera_height", 480, "image height in pixels", (8, 4096)),
            p("camera_fov_y_deg", 45.6, "vertical field of view (Kinect: about 45.6 deg)", (5.0, 170.0)))
        near = p("camera_near_m", 0.3, "nearest depth the camera measures (Kinect: about 0.5 m)", (0.01, 10.0))
        far = p("camera_far_m", 8.0, "farthest depth the camera measures", (0.1, 100.0))
        vacuum, vacuum_periods = self._declare_vacuum(rate_hz, intrinsics if camera_period else None, near, far,
                                                      dynamic=scenario.pr2 is None)
        map_to_odom = p("publish_map_to_odom", False, "vacuum robot: publish map -> odom on /tf from the ground truth, "
                        "for the simulator alone; leave it off when localisation or SLAM publishes map -> odom")
        world_state_file = p("world_state_file", "", "vacuum robot: resume the world (time, dirt) saved in this file "
                             "when it exists, and save it there at exit ('' = every run starts afresh)")
        resume_after_s = p("resume_after_s", 7200.0, "vacuum robot: simulated seconds between the saved world and "
                           "the resumed one; the floor gets dirty meanwhile (Eq. 6.1)", (0.0, 1e9))
        lock_step_period_s = p("lock_step_period_s", 0.0, "vacuum robot: stop at the start and at each multiple of "
                               "this many simulated seconds until a command arrives on cmd_vel (path_follower with "
                               "lock_step: true and control_rate_hz = 1 / this); 0: off", (0.0, 10.0))
        lock_step_timeout_s = p("lock_step_timeout_s", 10.0, "vacuum robot: after the first command, a lock-step "
                                "wait longer than this (wall seconds) is logged and the simulation goes on",
                                (0.1, 3600.0))
        self._waiting_for = _subscriber_counts(p(
            "wait_for_subscribers", "", "do not start the clock before these topics have these many subscribers: "
            "'topic:count topic:count ...' (count 1 if left out), e.g. 'dirt_sensor ground_truth/pose:2'; '' = "
            "start at once"))
        self._next_wait_log = 0.0
        joint_states_period = _period(p("joint_states_rate_hz", 50.0, "PR2: /joint_states per simulated second",
                                        (0.0, 1000.0)))
        contact = p(
            "sponge_contact_tolerance_m",
            0.01,
            "PR2: the sponge wipes when its face is this close to the table",
            (0.0, 0.1),
        )

        self.lock = threading.Lock()   # the simulation step and the arm action run on different threads
        self._published: dict[str, int] = {}
        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        if scenario.pr2 is not None:
            from cleanbot_sim.nodes.pr2_io import Pr2Interface
            sim = ManipulationSimulation(scenario, ManipulationConfig(rate_hz, intrinsics, near, far,
                                                                      contact_tolerance_m=contact), seed)
            self._robot = Pr2Interface(self, sim, {"camera": camera_period, "joint_states": joint_states_period})
            self.executor_threads = 2   # the arm action waits for the motion while the timer steps the world
        else:
            from cleanbot_sim.nodes.vacuum_io import VacuumInterface
            sim = VacuumSimulation(scenario, vacuum, seed)
            self._world_state_file = world_state_file
            if world_state_file and Path(world_state_file).is_file():
                try:
                    self.get_logger().info(resume_world_state(sim, world_state_file, resume_after_s))
                except ValueError as exc:
                    raise UserError(str(exc)) from None
            self._robot = VacuumInterface(self, sim, {**vacuum_periods, "camera": camera_period}, self._odom_variance,
                                          self._map_resolution, publish_map_to_odom=map_to_odom,
                                          lock_step_period_s=lock_step_period_s,
                                          lock_step_timeout_s=lock_step_timeout_s)
            on_parameters_set(self, {**{name: self._limit_setter(name) for name in _LIMITS},
                                     "p_clean": self._set_p_clean}, check={"p_clean": _p_clean})
        self._sim = sim
        self._wall_start = time.monotonic()
        # The simulator is the clock source: its own loop runs on the steady wall clock, never on /clock.
        self._step_timer = self.create_timer(self._step_period_s(), self._step,
                                             clock=RosClock(clock_type=ClockType.STEADY_TIME),
                                             callback_group=MutuallyExclusiveCallbackGroup())
        on_parameters_set(self, {"real_time_factor": self._set_real_time_factor})
        self.get_logger().info(f"{self._robot.describe()}; {rate_hz:g} Hz, real-time factor {self._rtf:g}")

    def _step_period_s(self) -> float:
        return self._sim.dt / self._rtf if self._rtf > 0 else 1e-4

    def _set_real_time_factor(self, value) -> str:
        self._rtf = float(value)
        self._step_timer.timer_period_ns = int(round(self._step_period_s() * 1e9))
        return f"one step every {self._step_period_s() * 1000:.2f} ms of wall time"

    def _limit_setter(self, name: str):
        def apply(value) -> str:
            with self.lock:
                config = self._sim.config
                config = replace(config, limits=replace(config.limits, **{name: float(value)}))
                self._sim.config = config
            return "applied from the next simulation step"
        return apply

    def _set_p_clean(self, value) -> str:
        with self.lock:
            self._sim.config = replace(self._sim.config, p_clean=_p_clean(value))
            p_clean = self._sim.p_clean
        return f"p_clean {p_clean:g} from the next ~/reset on"

    def _declare_vacuum(self, rate_hz, camera, near, far, dynamic: bool) -> tuple[VacuumConfig, dict]:
        """The vacuum robot's parameters (declared in every scenario, so one config/sim.yaml serves all); the
        speed and acceleration limits may be set at run time (dynamic) where the robot is the vacuum robot."""
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        d = lambda *a: declare(self, *a, dynamic=dynamic)  # noqa: E731
        self._odom_variance = (p("odom_variance_xy_m2", 1e-4, "x/y variance reported in /odom", (0.0, 1e6)),
                               p("odom_variance_yaw_rad2", 1e-3, "yaw variance reported in /odom", (0.0, 1e6)))
        periods = {"dirt": p("dirt_sensor_period_s", 0.1, "interval of /dirt_sensor readings", (0.001, 60.0)),
                   "scan": _period(p("scan_rate_hz", 10.0, "laser scans per simulated second (0: off)", (0.0, 1000.0)))}
        self._map_resolution = p("map_resolution_m", 0.05, "cell size of the published /map", (0.01, 1.0))
        config = VacuumConfig(
            rate_hz=rate_hz,
            limits=DiffDriveLimits(
                d("max_linear_m_s", 0.5, "top speed; may be set at run time", (0.0, 5.0)),
                d("max_angular_rad_s", 4.2, "top turn rate; may be set at run time", (0.0, 20.0)),
                d("max_linear_accel_m_s2", 1.0, "acceleration limit; may be set at run time", (0.01, 50.0)),
                d("max_angular_accel_rad_s2", 8.0, "angular acceleration limit; may be set at run time",
                  (0.01, 100.0)),
            ),
            odometry_noise=OdometryMotionModel.with_alphas(
                *(p(f"odom_alpha{i}", 0.0, f"odometry motion-model noise alpha{i}", (0.0, 10.0)) for i in range(1, 5))
            ),
            cmd_timeout_s=p("cmd_vel_timeout_s", 0.5, "stop when no /cmd_vel arrived for this long", (0.01, 60.0)),
            cleaning_unit=CleaningUnit(
                p("cleaning_width_m", 0.30, "width of the cleaning unit", (0.01, 2.0)),
                p("cleaning_depth_m", 0.05, "depth of the cleaning unit", (0.001, 2.0)),
                p("cleaning_offset_m", 0.0, "unit centre ahead of the robot centre", (-1.0, 1.0)),
            ),
            p_clean=self._checked_p_clean(d("p_clean", SCENARIO_P_CLEAN, "probability that the unit removes a speck "
                                            "it passes (Eq. 7.4); -1: the scenario's dirt.p_clean (0.8 where it "
                                            "gives none); may be set at run time, taking effect at the next "
                                            "~/reset")),
            frames=RobotFrames(
                odom=p("odom_frame", "odom", "odometry frame"),
                base=p("base_frame", "base_link", "robot frame"),
                camera_x_m=p("camera_x_m", 0.12, "camera ahead of the robot centre", (-1.0, 1.0)),
                camera_z_m=p("camera_z_m", 0.30, "camera height above the floor", (0.0, 3.0)),
                camera_pitch_rad=p("camera_pitch_rad", 0.0, "camera tilt, positive looks down", (-1.5, 1.5)),
                laser_z_m=p("laser_z_m", 0.15, "height of the laser's scan plane", (0.0, 3.0)),
            ),
            scan=ScanGeometry(
                p("scan_beams", 360, "beams per scan", (1, 10000)),
                math.radians(p("scan_fov_deg", 360.0, "field of view of the scan", (1.0, 360.0))),
                p("scan_min_range_m", 0.2, "rays start this far out (outside the robot)", (0.0, 10.0)),
                p("scan_max_range_m", 6.0, "maximum range", (0.1, 100.0)),
                p("scan_noise_m", 0.01, "standard deviation of the range noise", (0.0, 1.0)),
            ),
            camera=camera,
            camera_near_m=near,
            camera_far_m=far,
        )
        return config, periods

    @staticmethod
    def _checked_p_clean(value) -> float | None:
        try:
            return _p_clean(value)
        except ValueError as exc:
            raise UserError(f"parameter {exc}") from None

    def send(self, publisher, message) -> None:
        """Publish and count (the node reports what it published when it stops)."""
        publisher.publish(message)
        self._published[publisher.topic_name] = self._published.get(publisher.topic_name, 0) + 1

    def publish_clock(self) -> None:
        self.send(self._clock_pub, Clock(clock=s_to_stamp(self._sim.time_s)))

    def _subscribers_ready(self) -> bool:
        missing = [(topic, self.count_subscribers(topic), count) for topic, count in self._waiting_for
                   if self.count_subscribers(topic) < count]
        if not missing:
            self.get_logger().info("every awaited subscriber is there; starting the clock")
            self._waiting_for = []
            return True
        now = time.monotonic()
        if now >= self._next_wait_log:
            self._next_wait_log = now + 5.0
            self.get_logger().info("waiting for subscribers before starting the clock: " + ", ".join(
                f"{topic} {have}/{want}" for topic, have, want in missing))
        return False

    def _step(self) -> None:
        if self._waiting_for and not self._subscribers_ready():
            return
        if not getattr(self._robot, "ready_to_step", lambda: True)():
            return
        with self.lock:
            self._robot.step()
        self.publish_clock()

    def destroy_node(self):
        if getattr(self, "_world_state_file", ""):
            try:
                save_world_state(self._sim, self._world_state_file)
                self.get_logger().info(f"saved the world at {self._sim.time_s:.1f} s to {self._world_state_file}")
            except (OSError, ValueError) as exc:
                self.get_logger().error(f"cannot save the world to '{self._world_state_file}': {exc}; the next run "
                                        "starts afresh")
        wall = time.monotonic() - self._wall_start
        self.get_logger().info(f"simulated {self._sim.time_s:.1f} s in {wall:.1f} s wall; {self._robot.summary()}")
        published = ", ".join(f"{topic} {count}" for topic, count in sorted(self._published.items()))
        self.get_logger().info(f"published: {published}")
        self._sim.close()
        super().destroy_node()


def main(args=None):
    return run_node(SimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
