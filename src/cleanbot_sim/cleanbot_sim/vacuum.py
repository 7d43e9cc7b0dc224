"""The vacuum robot's world as one object: motion, bumper, odometry, dirt, laser and camera (no ROS here).

The sim node schedules it and turns its results into messages; the bag recorder and the benchmark drive it
directly, so all three simulate exactly the same robot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cleanbot_models.cleaning_unit import CleaningUnit
from cleanbot_models.odometry_motion_model import NOISE_FREE, OdometryMotionModel, sample_odometry_step
from cleanbot_models.scenario import Scenario
from cleanbot_sim.camera import CameraIntrinsics
from cleanbot_sim.diff_drive import DiffDriveLimits, integrate, limit_velocity
from cleanbot_sim.dirt_world import DirtWorld
from cleanbot_sim.laser import ScanGeometry
from cleanbot_sim.robot_frames import RobotFrames
from cleanbot_sim.world import BulletWorld


@dataclass(frozen=True)
class VacuumConfig:
    rate_hz: float = 50.0
    limits: DiffDriveLimits = DiffDriveLimits()
    odometry_noise: OdometryMotionModel = NOISE_FREE
    cmd_timeout_s: float = 0.5
    cleaning_unit: CleaningUnit = CleaningUnit()
    p_clean: float | None = None              # None: the scenario's (dirt.p_clean)
    frames: RobotFrames = RobotFrames()
    scan: ScanGeometry = ScanGeometry()
    camera: CameraIntrinsics | None = None    # None: no camera (and no visual shapes to build)
    camera_near_m: float = 0.3
    camera_far_m: float = 8.0


@dataclass
class VacuumSimulation:
    scenario: Scenario
    config: VacuumConfig = field(default_factory=VacuumConfig)
    seed: int = 0

    def __post_init__(self):
        self.world = BulletWorld(self.scenario, visuals=self.config.camera is not None)
        self.dock = tuple(self.scenario.dock if self.scenario.dock is not None else self.scenario.robot_start)
        self.dock_collides = self.world.collides(self.dock)   # before reset() puts the robot at its start
        self.time_s = 0.0
        self.distance_m = 0.0
        self.bumps = 0
        self.reset()

    @property
    def dt(self) -> float:
        return 1.0 / self.config.rate_hz

    @property
    def p_clean(self) -> float:
        """The p_clean the next reset gives the dirt: the configuration's, else the scenario's."""
        return self.config.p_clean if self.config.p_clean is not None else self.scenario.dirt_p_clean

    def reset(self, seed: int | None = None) -> None:
        """Robot at the scenario's start, odometry at zero, dirt as at start (for the seed) with the p_clean of now
        (a changed config.p_clean takes effect here); time goes on."""
        if seed is not None:
            self.seed = seed
        self.rng = np.random.default_rng(self.seed)
        self.dirt = DirtWorld.from_scenario(self.scenario, self.p_clean, self.rng, self.time_s)
        self.dirt.pollute(self.scenario.initial_pollution_h * 3600.0)
        self.pose = tuple(self.scenario.robot_start)
        self.start_collides = self.world.collides(self.pose)
        self.world.set_robot_pose(self.pose)
        self.odom_pose = (0.0, 0.0, 0.0)
        self.velocity = (0.0, 0.0)
        self.command = (0.0, 0.0)
        self.command_time_s = -math.inf
        self.removed_since_reading = 0

    def reseed(self, seed: int) -> None:
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.dirt.rng = self.rng

    def set_command(self, linear_m_s: float, angular_rad_s: float) -> None:
        if not (math.isfinite(linear_m_s) and math.isfinite(angular_rad_s)):
            raise ValueError(f"velocity command must be finite, got ({linear_m_s}, {angular_rad_s})")
        self.command = (float(linear_m_s), float(angular_rad_s))
        self.command_time_s = self.time_s

    def step(self) -> bool:
        """Advance by one step; returns whether the bumper hit something (the robot then stays where it was)."""
        dt = self.dt
        fresh = self.time_s - self.command_time_s <= self.config.cmd_timeout_s
        velocity = limit_velocity(self.command if fresh else (0.0, 0.0), self.velocity, self.config.limits, dt)
        candidate = integrate(self.pose, velocity[0], velocity[1], dt)
        bumped = self.world.collides(candidate)
        if bumped:
            self.bumps += 1
            velocity, candidate = (0.0, 0.0), self.pose
            self.world.set_robot_pose(candidate)
        previous = self.pose
        self.pose, self.velocity = candidate, velocity
        self.time_s += dt
        self.distance_m += math.hypot(candidate[0] - previous[0], candidate[1] - previous[1])
        self.odom_pose = sample_odometry_step(self.odom_pose, previous, candidate, self.config.odometry_noise, self.rng)
        if candidate != previous:
            self.removed_since_reading += self.dirt.clean([previous, candidate], self.config.cleaning_unit, self.time_s)
        return bumped

    def floor_dirt(self) -> np.ndarray:
        """The specks on every cell now (the ground truth): every cell's arrivals drawn up to the clock first."""
        self.dirt.settle(self.time_s)
        return self.dirt.dirt

    def read_dirt_sensor(self) -> int:
        """Eq. 7.6: the count for the dirt removed since the previous reading."""
        count = self.dirt.sense(self.removed_since_reading)
        self.removed_since_reading = 0
        return count

    def scan(self) -> np.ndarray:
        x, y, yaw = self.pose
        starts, ends = self.config.scan.ray_segments(x, y, self.config.frames.laser_z_m, yaw)
        return self.config.scan.ranges_from_hits(self.world.cast_rays(starts, ends), self.rng)

    def camera_pose(self) -> np.ndarray:
        """The camera's optical frame in the map (the frame TUM ground truth describes)."""
        return self.config.frames.world_from_optical(self.pose)

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """RGB and metric depth (NaN: no reading, also nearer than camera_near_m, REP-118)."""
        if self.config.camera is None:
            raise ValueError("this simulation has no camera")
        rgb, depth = self.world.render(self.config.camera, self.camera_pose(), self.config.camera_near_m,
                                       self.config.camera_far_m)
        depth[depth < self.config.camera_near_m] = np.nan
        return rgb, depth

    def spread_dirt(self, advance_time_s: float, xs, ys, amounts) -> int:
        """advance_time_s of simulated time passing at once (the clock jumps; the robot stands, its command
        dropped) with the pollution of that time under the intensity map (Eq. 6.1; the floor's arrivals are drawn
        up to the new time), then explicit amounts at points: the time between two traversals (Sec. 6.3, 7.3)."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        amounts = np.asarray(amounts, np.int64)
        if not math.isfinite(advance_time_s) or advance_time_s < 0:
            raise ValueError(f"advance_time_s must be a non-negative number, got {advance_time_s}")
        if not len(xs) == len(ys) == len(amounts):
            raise ValueError(f"x_m, y_m and amount must have the same length, got {len(xs)}, {len(ys)}, {len(amounts)}")
        # A Poisson draw of more than about 1e18 fails; a mean of 1e15 specks in a cell is no floor anyway.
        most = float(self.dirt.rate_per_s.max(initial=0.0)) * advance_time_s
        if most > 1e15:
            raise ValueError(f"advance_time_s {advance_time_s:g} would put about {most:.3g} specks in a cell; "
                             "ask for less time")
        grid = self.dirt.grid
        finite = np.isfinite(xs) & np.isfinite(ys)
        rows, cols = grid.cell_of(np.where(finite, xs, grid.origin_x_m - 1.0),
                                  np.where(finite, ys, grid.origin_y_m - 1.0))
        outside = ~grid.contains(rows, cols) | ~finite
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise ValueError(f"point ({xs[i]}, {ys[i]}) is outside the dirt map "
                             f"[{grid.origin_x_m}, {grid.origin_x_m + grid.width * grid.resolution_m}] x "
                             f"[{grid.origin_y_m}, {grid.origin_y_m + grid.height * grid.resolution_m}]")
        added = 0
        if advance_time_s > 0:
            self.time_s += advance_time_s
            added = self.dirt.settle(self.time_s)
            self.velocity, self.command, self.command_time_s = (0.0, 0.0), (0.0, 0.0), -math.inf
        if len(rows):
            self.dirt.add(rows, cols, amounts)
        return added + int(amounts.sum())

    def close(self) -> None:
        self.world.close()
