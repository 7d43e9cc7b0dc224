"""One cleaning episode of thesis ch. 7 without ROS: the simulator core (cleanbot_sim.vacuum, the ground truth:
pybullet laser, bumper, odometry noise, dirt and its removal by Eq. 7.4) drives with the same cores the nodes use
(joint_filter, replanning, cleaning_tours, path_following), so that Table 7.1 and Fig. 7.6 run hundreds of
episodes in minutes on the sweep runner (benchmarks/sweeps.py). The replanning_localizer node is this loop on the
ROS graph; the loop here is what it does, in simulated time, without message timing.

    run_episode(setup, rng) -> EpisodeResult

Strategies (thesis Sec. 7.3 and the issue's extra):
- replanning: the joint filter's belief replanned every replan_interval_s until the (1 - delta) policy is empty
  and no cell is held (Sec. 7.2.2); the robot steers on its estimate.
- no_replanning: the ch. 6 bounded-dirt plan of the prior, driven once on the estimate.
- systematic: boustrophedon lanes over the whole reachable floor, 0.025 m lane overlap, driven on the estimate.
- random_bounce: straight on until the bumper, then a turn on the spot by a random angle (uniform in (-pi, pi]),
  stopped after budget_m metres or budget_s seconds (the thesis's simulated baseline, Fig. 7.6 / Table 7.1).
- roomba: our stand-in for the Roomba's behaviour, with our assumptions as parameters (RoombaBehaviour): a spiral
  out from the start, then bouncing, with wall following for wall_follow_s after every third bump, and a local
  spiral where the dirt sensor counts at least spot_count specks; stopped by the same budget as random_bounce.
Success: every reachable cell's ground-truth dirt at the end is at most d_max (Table 7.1's criterion; its dirty
cells are reachable ones; on a learned map the cells no strategy can reach are counted apart).

Fig. 7.7's set-up: `scan` gives the robot another range sensor (the Xtion-like narrow one), `steer_on_truth` drives
the route on the true pose, and `compare_without_dirt` runs a second filter beside the first on the same odometry,
scans and dirt readings that leaves the dirt sensor out (plain localisation); both record the error of their most
likely particle at every filter step.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import stats

from cleanbot_dirt.cleaning_tours import CleaningTourPlanner
from cleanbot_dirt.floor_paths import FloorRoadmap, UnreachableError, coarsened_occupancy
from cleanbot_dirt.joint_filter import DirtModel, JointFilter
from cleanbot_dirt.likelihood_field import LikelihoodField, RangeModel
from cleanbot_dirt.particle_filter import ParticleSet
from cleanbot_dirt.path_following import BumpRecovery, Route, path_points
from cleanbot_dirt.replanning import Replanner
from cleanbot_models.grid import GridGeometry
from cleanbot_models.odometry_motion_model import OdometryMotionModel, move_by_odometry
from cleanbot_models.scenario import find_scenario
from cleanbot_models.steering import FollowerGains
from cleanbot_sim.laser import ScanGeometry
from cleanbot_sim.occupancy import robot_map
from cleanbot_sim.vacuum import VacuumConfig, VacuumSimulation

STRATEGIES = ("replanning", "no_replanning", "systematic", "random_bounce", "roomba")
MAP_RESOLUTION_M = 0.05


@dataclass(frozen=True)
class RoombaBehaviour:
    """Assumptions of our Roomba-like baseline (iRobot publishes no parameters; these are ours)."""
    spiral_growth_m_per_rad: float = 0.3 / (2 * math.pi)   # one unit width further out per turn
    spiral_radius_m: float = 1.0                            # the start spiral ends at this radius
    bumps_per_wall_follow: int = 3                          # every third bump follows the wall ...
    wall_follow_s: float = 8.0                              # ... for this long
    spot_count: int = 3                                     # a dirt count of at least this starts a spot spiral
    spot_radius_m: float = 0.4


@dataclass(frozen=True)
class EpisodeSetup:
    strategy: str
    spots: tuple[tuple[int, int, float], ...]     # (row, col, lambda_0) of the dirty cells of the dirt grid
    p_clean: float = 0.8
    d_max: float = 5.0
    confidence: float = 0.99
    particles: int = 500
    scenario: str = "apartment_spots"
    odometry_alphas: tuple[float, float, float, float] = (0.02, 0.02, 0.02, 0.02)
    replan_interval_s: float = 2.0
    filter_period_s: float = 0.1        # scans and dirt readings (the simulator's 10 Hz)
    speed_m_s: float = 0.3
    max_time_s: float = 3600.0
    budget_m: float = math.inf          # random bounce / roomba: stop after this distance ...
    budget_s: float = math.inf          # ... or this time
    roomba: RoombaBehaviour = field(default_factory=RoombaBehaviour)
    # Instead of spots: the floor's true dirt and the prior d_0 as whole (H, W) arrays of the dirt grid (a run on a
    # learned map: cleaning_days.npz), and the rectangle (min_x, min_y, max_x, max_y) the systematic sweep covers.
    truth: np.ndarray | None = None
    prior: np.ndarray | None = None
    coverage_area: tuple[float, float, float, float] | None = None
    scan: ScanGeometry | None = None      # the robot's range sensor (None: the simulator's 360 degree laser)
    steer_on_truth: bool = False          # follow the route on the true pose instead of the estimate
    compare_without_dirt: bool = False    # a second filter on the same readings, without the dirt sensor

    def __post_init__(self):
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {', '.join(STRATEGIES)}, not '{self.strategy}'")


@dataclass
class EpisodeResult:
    strategy: str
    success: bool
    distance_m: float
    time_s: float
    path_changes: int
    dirt_left: list[int]                # ground truth of each spot at the end
    max_dirt_left_anywhere: int         # the highest true dirt left on a reachable cell
    belief_left: list[float]            # the filter's expected dirt of each spot (NaN for bounce strategies)
    quantile_ok: bool                   # every spot's (1 - delta) Poisson quantile of the belief <= d_max
    bumps: int
    route: list[tuple[float, float]]    # the first route driven (x, y), for the same-seed check
    wall_s: float
    finished: bool                      # the strategy ended by itself (not by max_time_s)
    mean_pose_error_m: float
    unreachable_above_d_max: int        # cells above d_max at the end that the robot cannot reach (not judged)
    above_d_max: int                    # reachable cells above d_max at the end (0: success)
    # The error (m) of the most likely particle at every filter step, with the dirt sensor and (compare_without_dirt)
    # without it.
    most_likely_errors: list[float] = field(default_factory=list)
    most_likely_errors_without_dirt: list[float] = field(default_factory=list)


def floor_planner(scenario, dirt_grid: GridGeometry, dock_xy, speed_m_s: float = 0.3):
    """(map geometry, occupancy, roadmap, tour planner) of a scenario's floor: the map the robot is given (its
    occupancy at MAP_RESOLUTION_M, or its recorded map), the roadmap with cleaning_planner's defaults (0.17 m radius,
    0.05 m margin, 0.10 m places), tours from the dock."""
    geometry, occupancy = robot_map(scenario, MAP_RESOLUTION_M)
    factor = max(1, round(0.10 / geometry.resolution_m))
    roadmap = FloorRoadmap(*coarsened_occupancy(occupancy, geometry, factor), 0.17, False, 0.05)
    planner = CleaningTourPlanner(roadmap, dirt_grid, tuple(dock_xy)[:2], speed_m_s, 0.08, None, 10, 3, seed=0)
    return geometry, occupancy, roadmap, planner


class _World:
    """The simulator, the map and the dirt grid of one episode."""

    def __init__(self, setup: EpisodeSetup, seed: int):
        self.scenario = find_scenario(setup.scenario)
        noise = OdometryMotionModel.with_alphas(*setup.odometry_alphas)
        config = VacuumConfig(odometry_noise=noise, p_clean=setup.p_clean)
        if setup.scan is not None:
            config = replace(config, scan=setup.scan)
        self.sim = VacuumSimulation(self.scenario, config, seed)
        self.dirt_grid = self.sim.dirt.grid
        self.dock = self.sim.dock
        self.map_geometry, self.occupancy, self.roadmap, self.planner = floor_planner(
            self.scenario, self.dirt_grid, self.dock, setup.speed_m_s)

    def reachable(self, cells) -> np.ndarray:
        """Which of the (row, col) cells the robot can clean from the dock."""
        ok, _ = self.planner.reachable([tuple(int(v) for v in c) for c in cells])
        ok = set(ok)
        return np.array([tuple(int(v) for v in c) in ok for c in cells], bool)


def spots_prior(grid: GridGeometry, spots) -> np.ndarray:
    prior = np.zeros(grid.shape)
    for row, col, rate in spots:
        prior[int(row), int(col)] = rate
    return prior


def run_episode(setup: EpisodeSetup, rng: np.random.Generator) -> EpisodeResult:
    began = time.perf_counter()
    seed = int(rng.integers(2**31 - 1))
    world = _World(setup, seed)
    sim, grid = world.sim, world.dirt_grid
    # The true dirt: a Poisson draw of each spot's lambda_0 (the prior is that lambda_0, as in Table 7.1), or the
    # given floor.
    cells = np.array([(r, c) for r, c, _ in setup.spots], int).reshape(-1, 2)
    if setup.truth is not None:
        rows, cols = np.nonzero(np.asarray(setup.truth) > 0)
        amounts = np.asarray(setup.truth)[rows, cols].astype(np.int64)
        prior = np.asarray(setup.prior, float)
    else:
        rows, cols = cells[:, 0], cells[:, 1]
        amounts = rng.poisson([rate for _, _, rate in setup.spots])
        prior = spots_prior(grid, setup.spots)
    centres_x, centres_y = grid.cell_centres()
    sim.spread_dirt(0.0, centres_x[rows, cols], centres_y[rows, cols], amounts)
    driver = _Driver(setup, world, prior, rng)
    finished = driver.run()
    truth = sim.floor_dirt()
    left = [int(truth[r, c]) for r, c in cells]
    belief = driver.belief_at(cells)
    # Success is judged on the cells the robot can reach: no strategy cleans the others (counted apart).
    dirty = np.argwhere(truth > setup.d_max)
    reachable = world.reachable(dirty) if len(dirty) else np.zeros(0, bool)
    quantile_ok = bool(np.all(stats.poisson.ppf(setup.confidence, np.maximum(belief, 1e-12)) <= setup.d_max)) \
        if np.isfinite(belief).all() else False
    reachable_truth = truth.copy()
    reachable_truth[tuple(dirty[~reachable].T)] = 0
    result = EpisodeResult(setup.strategy, not bool(reachable.any()),
                           sim.distance_m, sim.time_s, driver.path_changes, left, int(reachable_truth.max()),
                           [float(b) for b in belief], quantile_ok, sim.bumps, driver.first_route,
                           time.perf_counter() - began, finished, driver.mean_pose_error(),
                           int((~reachable).sum()), int(reachable.sum()), driver.most_likely_errors,
                           driver.most_likely_errors_without_dirt)
    sim.close()
    return result


class _Driver:
    """The robot's side: localisation, the strategy's route or behaviour, the follower."""

    def __init__(self, setup: EpisodeSetup, world: _World, prior: np.ndarray, rng: np.random.Generator):
        self.setup, self.world, self.sim, self.rng = setup, world, world.sim, rng
        self.gains = FollowerGains(linear_speed_m_s=setup.speed_m_s)
        self.bumps = BumpRecovery(1.0, 0.1, 3)
        self.path_changes = 0
        self.first_route: list[tuple[float, float]] = []
        self.pose_errors: list[float] = []
        self.most_likely_errors: list[float] = []
        self.most_likely_errors_without_dirt: list[float] = []
        self.joint: JointFilter | None = None
        self.without_dirt: JointFilter | None = None
        self.replanner: Replanner | None = None
        self.route: Route | None = None
        self.motion = OdometryMotionModel.with_alphas(*setup.odometry_alphas)
        if setup.strategy in ("random_bounce", "roomba"):
            return
        # The localizer caps its laser_max_range at the scan's range_max alike.
        max_range = min(RangeModel().laser_max_range, self.sim.config.scan.max_range_m)
        self.field = LikelihoodField(world.occupancy, world.map_geometry, RangeModel(laser_max_range=max_range))
        roadmap, planner = world.roadmap, world.planner
        start = self.sim.pose
        particles = ParticleSet.gaussian(start, np.diag([1e-4, 1e-4, 1e-4]), setup.particles, rng)
        self.joint = JointFilter(particles, world.dirt_grid, prior, DirtModel(setup.p_clean), rng)
        if setup.compare_without_dirt:     # its own random stream, so that the first filter's draws stay as they are
            own = np.random.default_rng(rng.integers(2**63))
            twin = ParticleSet.gaussian(start, np.diag([1e-4, 1e-4, 1e-4]), setup.particles, own)
            self.without_dirt = JointFilter(twin, world.dirt_grid, prior, DirtModel(setup.p_clean), own)
        if setup.strategy == "systematic":
            area = None
            if setup.coverage_area is not None:
                x, y = roadmap.geometry.cell_centres()
                x0, y0, x1, y1 = setup.coverage_area
                area = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
            tour, _ = planner.full_coverage(0.30 - 0.025, area)
            self._drive(tour.route_xy)
        else:
            self.replanner = Replanner(planner, setup.d_max, setup.confidence)
            first = self.replanner.start(prior, robot_xy=start[:2])
            self._drive(first.tour.route_xy)
        self.first_route = [tuple(map(float, p)) for p in self.route.points]

    def _drive(self, route_xy) -> None:
        self.route = Route(path_points(np.asarray(route_xy, float).tolist()))
        self.bumps.reset()

    # --- the loop --------------------------------------------------------------------------------
    def run(self) -> bool:
        if self.setup.strategy in ("random_bounce", "roomba"):
            return self._bounce()
        sim, setup = self.sim, self.setup
        odom_at_filter = sim.odom_pose
        estimate, odom_at_estimate = sim.pose, sim.odom_pose
        next_filter, next_replan = setup.filter_period_s, setup.replan_interval_s
        scan_angles = sim.config.scan.angles
        scan_angles = scan_angles() if callable(scan_angles) else scan_angles
        max_range = sim.config.scan.max_range_m
        while sim.time_s < setup.max_time_s:
            if sim.time_s >= next_filter - 1e-9:
                next_filter += setup.filter_period_s
                joint = self.joint
                before = joint.held_cells
                ranges = sim.scan()
                ranges = np.where(ranges >= max_range, np.inf, ranges)
                count = sim.read_dirt_sensor()
                self.most_likely_errors.append(
                    self._filter_step(joint, odom_at_filter, ranges, scan_angles, count))
                if self.without_dirt is not None:
                    self.most_likely_errors_without_dirt.append(
                        self._filter_step(self.without_dirt, odom_at_filter, ranges, scan_angles, None))
                odom_at_filter = sim.odom_pose
                if self.replanner is not None:
                    self._passed(np.setdiff1d(before, joint.held_cells))
                mean, _ = joint.particles.mean_and_covariance()
                estimate, odom_at_estimate = tuple(mean), sim.odom_pose
                self.pose_errors.append(math.hypot(mean[0] - sim.pose[0], mean[1] - sim.pose[1]))
            if self.replanner is not None and sim.time_s >= next_replan - 1e-9:
                next_replan += setup.replan_interval_s
                if self._replan(estimate) and setup.strategy == "replanning":
                    return True
            if self.route.done and setup.strategy != "replanning":
                return True
            pose = sim.pose if setup.steer_on_truth else move_by_odometry(estimate, odom_at_estimate, sim.odom_pose)
            backing = self.bumps.command(sim.time_s)
            v, w = backing if backing is not None else self.route.steer(pose, self.gains)
            sim.set_command(v, w)
            if sim.step():
                self.bumps.bumped(sim.time_s, self.route)
        return False

    def _filter_step(self, joint: JointFilter, odom_from, ranges, angles, count: int | None) -> float:
        """Eq. 7.9 / 7.10 for one filter period (count None: without the dirt sensor); returns the error (m) of the
        most likely particle, before resampling."""
        joint.move(odom_from, self.sim.odom_pose, self.motion)
        joint.weigh_scan(self.field.scan_log_likelihood(joint.particles.poses, ranges, angles))
        if count is not None:
            joint.weigh_dirt_reading(count)
        x, y, _ = joint.particles.poses[int(np.argmax(joint.particles.weights))]
        joint.resample_if_degenerate()
        return math.hypot(x - self.sim.pose[0], y - self.sim.pose[1])

    def _passed(self, released) -> None:
        width = self.world.dirt_grid.width
        if len(released):
            self.replanner.passed([divmod(int(c), width) for c in released])

    def _replan(self, estimate) -> bool:
        """Sec. 7.2.2's step; True when the run is over (policy empty, nothing held)."""
        if self.setup.strategy != "replanning":
            return False
        joint, replanner = self.joint, self.replanner
        if self.route.done:
            replanner.forget_route()     # at the route's end with cells still in the policy: route from here
        try:
            replan = replanner.replan(joint.belief(), joint.held_cells, estimate[:2], self.route.done)
        except UnreachableError:
            return False
        if replan.changed:
            self._drive(replan.tour.route_xy)
            self.path_changes = replanner.path_changes
        return replan.finished

    def _bounce(self) -> bool:
        """Random bounce, or the Roomba-like behaviour, until the budget (no localisation: bumper only)."""
        sim, setup = self.sim, self.setup
        roomba = setup.roomba if setup.strategy == "roomba" else None
        mode = "spiral" if roomba else "straight"      # straight | turn | spiral | wall
        turn_left, wall_until, spiral_angle, bumps = 0.0, 0.0, 0.0, 0
        spiral_limit = roomba.spiral_radius_m if roomba else 0.0
        next_reading = setup.filter_period_s
        while sim.time_s < setup.max_time_s:
            if sim.distance_m >= setup.budget_m or sim.time_s >= setup.budget_s:
                return True
            v, w = setup.speed_m_s, 0.0
            if mode == "turn":
                v, w = 0.0, math.copysign(1.5, turn_left)
                turn_left -= w * sim.dt
                if turn_left * w <= 0:        # turned far enough
                    mode = "wall" if roomba and sim.time_s < wall_until else "straight"
            elif mode == "spiral":
                radius = max(0.05, roomba.spiral_growth_m_per_rad * spiral_angle)
                w = v / radius
                spiral_angle += w * sim.dt
                if radius >= spiral_limit:
                    mode = "straight"
            elif mode == "wall":
                w = -0.6                       # curve right, into the wall; each contact turns a little left
                if sim.time_s >= wall_until:
                    mode = "straight"
            if roomba and sim.time_s >= next_reading - 1e-9:
                next_reading += setup.filter_period_s
                if sim.read_dirt_sensor() >= roomba.spot_count and mode in ("straight", "wall"):
                    mode, spiral_angle, spiral_limit = "spiral", 0.0, roomba.spot_radius_m
            sim.set_command(v, w)
            if sim.step():
                bumps += 1
                if roomba and mode == "wall":
                    turn_left = math.pi / 6
                elif roomba and bumps % roomba.bumps_per_wall_follow == 0:
                    turn_left, wall_until = math.pi / 2, sim.time_s + roomba.wall_follow_s
                else:
                    turn_left = float(self.rng.uniform(-math.pi, math.pi))
                mode = "turn"
        return False

    # --- results -------------------------------------------------------------------------------
    def belief_at(self, cells: np.ndarray) -> np.ndarray:
        if self.joint is None:
            return np.full(len(cells), np.nan)
        belief = self.joint.belief()
        return belief[cells[:, 0], cells[:, 1]]

    def mean_pose_error(self) -> float:
        return float(np.mean(self.pose_errors)) if self.pose_errors else math.nan
