"""sim node: owns the simulated world and drives simulated time; stands in for the Roomba and PR2 drivers.

The scenario decides the robot. Vacuum robot (apartment scenarios): /clock, odom, /tf (odom -> base_link),
/tf_static, ground_truth/pose, bumper, dirt_sensor, scan, the RGB-D camera (camera/rgb/image_color rgb8,
camera/depth/image 32FC1 metres, camera/rgb/camera_info, camera/depth/camera_info), /map (latched); cmd_vel in;
services ~/reset, ~/set_seed, ~/spread_dirt, ground_truth/dirt (for evaluation only). PR2 (table, objects):
/clock, /joint_states, the head camera on the same camera topics, the action arm_controller/execute_trajectory
and the topic arm_controller/command. The world advances 1/rate_hz simulated seconds per step, at
real_time_factor times wall speed (0: as fast as possible); every other node runs with use_sim_time.
"""
from __future__ import annotations

import math
import threading
import time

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
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.stamps import s_to_stamp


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
            "real_time_factor", 1.0, "simulated seconds per wall second (0: as fast as possible)", (0.0, 1000.0)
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
        vacuum, vacuum_periods = self._declare_vacuum(rate_hz, intrinsics if camera_period else None, near, far)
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
            self._robot = VacuumInterface(self, sim, {**vacuum_periods, "camera": camera_period}, self._odom_variance,
                                          self._map_resolution)
        self._sim = sim
        period = sim.dt / self._rtf if self._rtf > 0 else 1e-4
        self._wall_start = time.monotonic()
        # The simulator is the clock source: its own loop runs on the steady wall clock, never on /clock.
        self.create_timer(period, self._step, clock=RosClock(clock_type=ClockType.STEADY_TIME),
                          callback_group=MutuallyExclusiveCallbackGroup())
        self.get_logger().info(f"{self._robot.describe()}; {rate_hz:g} Hz, real-time factor {self._rtf:g}")

    def _declare_vacuum(self, rate_hz, camera, near, far) -> tuple[VacuumConfig, dict]:
        """The vacuum robot's parameters (declared in every scenario, so one config/sim.yaml serves all)."""
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._odom_variance = (p("odom_variance_xy_m2", 1e-4, "x/y variance reported in /odom", (0.0, 1e6)),
                               p("odom_variance_yaw_rad2", 1e-3, "yaw variance reported in /odom", (0.0, 1e6)))
        periods = {"dirt": p("dirt_sensor_period_s", 0.1, "interval of /dirt_sensor readings", (0.001, 60.0)),
                   "scan": _period(p("scan_rate_hz", 10.0, "laser scans per simulated second (0: off)", (0.0, 1000.0)))}
        self._map_resolution = p("map_resolution_m", 0.05, "cell size of the published /map", (0.01, 1.0))
        config = VacuumConfig(
            rate_hz=rate_hz,
            limits=DiffDriveLimits(
                p("max_linear_m_s", 0.5, "top speed", (0.0, 5.0)),
                p("max_angular_rad_s", 4.2, "top turn rate", (0.0, 20.0)),
                p("max_linear_accel_m_s2", 1.0, "acceleration limit", (0.01, 50.0)),
                p("max_angular_accel_rad_s2", 8.0, "angular acceleration limit", (0.01, 100.0)),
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
            p_clean=p("p_clean", 0.8, "probability that the unit removes a speck it passes (Eq. 7.4)", (0.0, 1.0)),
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

    def send(self, publisher, message) -> None:
        """Publish and count (the node reports what it published when it stops)."""
        publisher.publish(message)
        self._published[publisher.topic_name] = self._published.get(publisher.topic_name, 0) + 1

    def _step(self) -> None:
        with self.lock:
            self._robot.step()
            stamp = s_to_stamp(self._sim.time_s)
        self.send(self._clock_pub, Clock(clock=stamp))

    def destroy_node(self):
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
