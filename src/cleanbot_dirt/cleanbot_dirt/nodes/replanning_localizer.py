"""replanning_localizer node: cleaning with a guarantee (thesis ch. 7): the joint pose + dirt particle filter
(joint_filter) that localises the robot and tracks the dirt its unit removed, and the replanning of the cleaning
route on that belief (replanning) until every cell is below d_max with confidence 1 - delta.

It is the localizer (same inputs, parameters, outputs and bad-input handling: scan, odom, /tf_static, map,
initialpose -> pose, particles, map -> odom on /tf) whose filter also carries dirt, plus:
Subscribes dirt_sensor (cleanbot_msgs/DirtSensorReading: the count of specks removed in the interval before its
stamp, Eq. 7.6), dirt_map (cleanbot_msgs/DirtMap, latched: the learned ch. 6 map; its expected_dirt at its stamp is
the prior d_0, Eq. 6.3) and dock_pose (geometry_msgs/PoseStamped, latched, optional: overrides dock_x / dock_y).
Publishes plan (nav_msgs/Path, latched: the route for the path follower; an empty path when the run is over),
~/belief (cleanbot_msgs/DirtMap: the expected dirt left, rate zero), ~/belief_view (nav_msgs/OccupancyGrid of it,
scaled so that d_max is 100) and ~/status (std_msgs/String, latched): "waiting: <what>", "running: <replans>
replans, <changes> path changes, <n> cells in the policy, <h> held" or "finished: ...".

The run starts once the map, the prior and a first filter update are in: the bounded-dirt plan of the prior from the
robot to the dock (Sec. 7.2.2). Every replan_interval_s (the node's clock: simulated time with use_sim_time) the
(1 - delta)-quantile policy is computed on the belief over the cells no particle holds; a policy naming a cell the
route no longer visits gives a new route (warm-started) to the follower, counted as a path change; so does a policy
with cells left once the estimate has passed the route's last pose (within route_tolerance_m). The run is over
when the policy is empty and no cell under the particles' units is above the rule on its belief now (replanning's
docstring): then the node publishes an empty path (the follower stops), saves the belief to belief_file and, with
exit_when_finished, exits with status 0. Nothing it does reads /ground_truth.

A dirt reading waits for the odometry of its stamp, as a scan does: the filter moves the particles (their units
removing dirt) to that odometry, then weighs the count (readings ready together, when the node is behind, as one).
Bad input is refused with its reason and changes nothing:
a reading with a non-finite or non-positive interval or a count above max_dirt_count (a count cannot be negative or
NaN on the wire: uint32), a reading before the run started (counted, reported at exit), a dirt map whose grid does
not cover the map's floor, a map the roadmap cannot be built on. A route that cannot be planned (the robot's
position no place to drive from) keeps the old route and is logged. A kidnapped robot shows as particles that fit
the scans badly: logged (best per-beam likelihood below poor_fit_per_beam), and an initialpose re-initialises the
poses (the held cells collapse to their weighted means first). The belief is saved atomically at exit (Ctrl-C).
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.task import Future
from std_msgs.msg import String

from cleanbot_dirt.convert import dirt_arrays_from_msg, dirt_view_cells, occupancy_from_msg, route_path_msg
from cleanbot_dirt.floor_paths import UnreachableError
from cleanbot_dirt.joint_filter import DirtModel, JointFilter
from cleanbot_dirt.nodes.localizer import LocalizerNode
from cleanbot_dirt.nodes.tour_parameters import declare_tour_parameters, dock_from_msg
from cleanbot_dirt.particle_filter import ParticleSet
from cleanbot_dirt.path_following import Route, path_points
from cleanbot_dirt.replanning import Replanner
from cleanbot_models.cleaning_unit import CleaningUnit
from cleanbot_models.grid import GridGeometry
from cleanbot_models.steering import FollowerGains
from cleanbot_msgs.msg import DirtMap, DirtSensorReading
from cleanbot_tools.errors import UserError
from cleanbot_tools.grid_messages import dirt_grid_msg, occupancy_grid_msg
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s

READING_QUEUE_DEPTH = 1000
EXIT_DELAY_S = 1.0     # node clock: between the run's end (empty path, status) and the exit with exit_when_finished


class ReplanningLocalizerNode(LocalizerNode):
    def __init__(self, **node_options):
        super().__init__("replanning_localizer", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._d_max = p("d_max", 5.0, "every cell ends with at most this much dirt (specks)", (0.0, 1e9))
        self._confidence = p("confidence", 0.99, "1 - delta: the probability each cell is below d_max at the end",
                             (1e-6, 1.0 - 1e-9))
        unit = CleaningUnit()
        try:
            self._dirt_model = DirtModel(
                p_clean=p("p_clean", 0.8, "share of the specks under the unit that one pass removes (Eq. 7.4)",
                          (0.0, 1.0)),
                unit=CleaningUnit(p("unit_width_m", unit.width_m, "width of the cleaning unit (m)", (0.001, 5.0)),
                                  p("unit_depth_m", unit.depth_m, "depth of the cleaning unit along the drive (m)",
                                    (0.001, 5.0)),
                                  p("unit_offset_m", unit.offset_m, "the unit's centre ahead of the base (m)",
                                    (-5.0, 5.0))),
                count_floor=p("count_floor", 0.1, "a particle that removed nothing scores a count above zero as if "
                              "it had removed this (Eq. 7.6 gives it zero)", (1e-9, 1e6)))
        except ValueError as exc:
            raise UserError(f"parameters: {exc}") from None
        self._replan_interval = p("replan_interval_s", 2.0, "time between replans (s, the node's clock)",
                                  (0.01, 3600.0))
        self._max_count = p("max_dirt_count", 100000, "a dirt reading counting more than this is refused as a "
                            "sensor fault", (1, 2**31 - 1))
        # 0.25: the simulated apartment's scan scores 1.9 per beam at the true pose, 0.18 at 0.3 m and 0.3 rad off,
        # 0.07 in the sofa 4.6 m away
        self._poor_fit = p("poor_fit_per_beam", 0.25, "log a kidnapping when the best particle's likelihood per "
                           "beam (geometric mean) falls below this", (0.0, 100.0))
        self._belief_file = p("belief_file", "", "the dirt belief is saved here (.npz) at the end and at exit; '' "
                              "saves nothing")
        self._exit_when_finished = p("exit_when_finished", False, "exit (status 0) when the run is over")
        self._route_tolerance = p("route_tolerance_m", 0.15, "a route's pose counts as passed when the estimate comes "
                                  "this close (the follower's tolerance and its dead reckoning between estimates)",
                                  (0.001, 5.0))
        self._frame = self._map_frame
        self._tours = declare_tour_parameters(self, seed=self._seed)
        self._dock = tuple(self._tours.dock_xy)
        self._roadmap = None
        self._map_geometry: GridGeometry | None = None
        self._prior: tuple[GridGeometry, np.ndarray, float] | None = None
        self._joint: JointFilter | None = None
        self._replanner: Replanner | None = None
        self._readings: list[tuple[float, int]] = []          # (stamp, count) waiting for their odometry
        self._route: Route | None = None                      # the route sent, its poses passed by the estimate
        self._route_problem = ""                              # why the last replan found no route ('' if it did)
        self._merged_readings = 0                             # readings taken together with others (behind)
        self._replans = 0
        self._state = "waiting"
        self._poor_fit_logged = False
        self.finished = Future() if self._exit_when_finished else None
        self.exit_code = 0
        self._plan_pub = self.create_publisher(Path, "plan", LATCHED)
        self._belief_pub = self.create_publisher(DirtMap, "~/belief", LATCHED)
        self._view_pub = self.create_publisher(OccupancyGrid, "~/belief_view", LATCHED)
        self._status_pub = self.create_publisher(String, "~/status", LATCHED)
        self.create_subscription(DirtSensorReading, "dirt_sensor", self._on_reading, READING_QUEUE_DEPTH)
        self.create_subscription(DirtMap, "dirt_map", self._on_dirt_map, LATCHED)
        self.create_subscription(PoseStamped, "dock_pose", self._on_dock, LATCHED)
        self.create_timer(self._replan_interval, self._on_replan_timer)
        self._publish_status("waiting: the map, the dirt map and a first pose")

    # --- inputs --------------------------------------------------------------------------------
    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            occupancy, geometry = occupancy_from_msg(msg)
            roadmap = self._tours.roadmap(occupancy, geometry)
        except ValueError as exc:
            self.get_logger().error(f"ignored a map of {msg.info.width}x{msg.info.height} cells: {exc}")
            return
        field = self._field
        super()._on_map(msg)
        if self._field is not field:                # the localiser took it
            self._roadmap, self._map_geometry = roadmap, geometry
            if self._replanner is not None:
                self._replanner.tours = self._tours.planner(roadmap, self._joint.grid, self._dock)

    def _on_dirt_map(self, msg: DirtMap) -> None:
        try:
            grid, expected, _rate, stamp_s = dirt_arrays_from_msg(msg)
            if self._map_geometry is not None:
                _check_covers(grid, self._map_geometry)
        except ValueError as exc:
            self.get_logger().error(f"ignored a dirt map: {exc}")
            return
        if self._joint is not None:
            self.get_logger().info("a dirt map came after the run started: the run keeps its prior")
            return
        self._prior = (grid, expected, stamp_s)
        self.get_logger().info(f"prior dirt map of {grid.width}x{grid.height} cells: {expected.sum():.0f} specks "
                               f"expected, highest {expected.max():.1f}")

    def _on_dock(self, msg: PoseStamped) -> None:
        try:
            self._dock = dock_from_msg(msg, self._frame)
        except ValueError as exc:
            self.get_logger().error(str(exc))

    def _on_reading(self, msg: DirtSensorReading) -> None:
        stamp_s, interval_s, count = stamp_to_s(msg.header.stamp), float(msg.interval_s), int(msg.count)
        if not (math.isfinite(interval_s) and interval_s > 0 and math.isfinite(stamp_s)):
            self.get_logger().error(f"ignored a dirt reading with interval_s {interval_s} at {stamp_s} s: the "
                                    "interval must be a positive number of seconds")
            return
        if not 0 <= count <= self._max_count:
            self.get_logger().error(f"ignored a dirt reading of {count} specks: more than max_dirt_count "
                                    f"({self._max_count}), a sensor fault")
            return
        if self._joint is None:
            self._count_ignored("dirt readings before the run started", "no pose, map or dirt map prior yet")
            return
        self._readings.append((stamp_s, count))
        self._readings.sort()
        self._take_readings()

    def _on_new_odometry(self) -> None:
        self._take_readings()
        super()._on_new_odometry()

    def _take_readings(self) -> None:
        """The readings whose odometry is known: the particles moved to the last one's, then weighed by the count.
        One reading at a time as they come; when several are ready at once (the node fell behind on a loaded
        machine), they are taken as one reading of their summed count over their summed interval (Eq. 7.6 with
        the dirt removed over all of them): the filter catches up instead of falling further behind."""
        ready, odom = [], None
        while self._readings and self._joint is not None:
            stamp_s, count = self._readings[0]
            at = self._odometry.at(stamp_s)
            if at is None:
                if stamp_s < self._odometry.oldest_s:
                    self._readings.pop(0)
                    self._count_ignored("dirt readings older than the odometry kept")
                    continue
                break                                    # its odometry has not come yet
            ready.append(self._readings.pop(0))
            odom = at
        if not ready:
            return
        if len(ready) > 1:
            self._merged_readings += len(ready)
        self._move_to(odom)
        self._joint.weigh_dirt_reading(sum(count for _, count in ready))
        self._resample()

    # --- the joint filter in the localiser's steps ----------------------------------------------
    def _move(self, odom_from, odom_to) -> None:
        if self._joint is None:
            super()._move(odom_from, odom_to)
            return
        before = self._joint.held_cells
        self._joint.move(odom_from, odom_to, self._motion)
        self._passed(np.setdiff1d(before, self._joint.held_cells))

    def _weigh_scan(self, log_likelihoods: np.ndarray, ranges: np.ndarray) -> None:
        best = float(np.exp(np.max(log_likelihoods) / max(1, self._field.scored_beam_count(ranges))))
        if best < self._poor_fit and not self._poor_fit_logged:
            self.get_logger().warning(f"the particles fit the scan badly (best likelihood per beam {best:.3f} < "
                                      f"poor_fit_per_beam {self._poor_fit:g}): is the robot where the filter "
                                      "thinks? An initialpose re-initialises it")
        self._poor_fit_logged = best < self._poor_fit
        if self._joint is None:
            super()._weigh_scan(log_likelihoods, ranges)
        else:
            self._joint.weigh_scan(log_likelihoods)

    def _resample(self) -> None:
        if self._joint is None:
            super()._resample()
        else:
            self._joint.resample_if_degenerate(self._resample_below)

    def _replace_particles(self, particles: ParticleSet) -> None:
        super()._replace_particles(particles)
        if self._joint is not None:
            self._passed(self._joint.replace_particles(particles))
            self._replanner.forget_route()       # the next replan routes from where the robot now is

    def _passed(self, cells: np.ndarray) -> None:
        if len(cells) and self._replanner is not None:
            self._replanner.passed([divmod(int(c), self._joint.grid.width) for c in cells])

    # --- the run -------------------------------------------------------------------------------
    def _on_replan_timer(self) -> None:
        if self._state == "finished":
            return
        if self._joint is None:
            self._try_start()
            return
        self._replans += 1
        joint, replanner = self._joint, self._replanner
        held = joint.held_cells
        mean, _ = self._particles.mean_and_covariance()
        route_done = self._route is not None and self._route.done
        if route_done:
            replanner.forget_route()   # the robot is at the route's end: cells still due get a route from here
        try:
            replan = replanner.replan(joint.belief(), held, mean[:2], route_done)
        except UnreachableError as exc:
            if str(exc) != self._route_problem:      # logged once while it lasts (every replan would repeat it)
                self.get_logger().error(f"replan {self._replans}: kept the old route: {exc}")
            self._route_problem = str(exc)
            self._publish_status(f"running: {self._replans} replans, {replanner.path_changes} path changes; the "
                                 f"route is kept: {exc}")
            return
        self._route_problem = ""
        if replan.changed:
            self._send_route(replan.tour.route_xy)
            self.get_logger().info(f"replan {self._replans}: {len(replan.policy)} cells, a new route of "
                                   f"{replan.tour.length_m:.1f} m (path change {replanner.path_changes})")
        self._publish_belief()
        if replan.finished:
            self._finish()
        else:
            self._publish_status(self._running_status(len(replan.policy), len(held)))

    def _try_start(self) -> None:
        missing = [what for what, have in (("the map", self._roadmap is not None),
                                           ("the dirt map", self._prior is not None),
                                           ("a first pose", self._updates > 0)) if not have]
        if missing:
            self._publish_status("waiting: " + ", ".join(missing))
            return
        grid, expected, stamp_s = self._prior
        try:
            _check_covers(grid, self._map_geometry)
        except ValueError as exc:
            self.get_logger().error(f"dropped the dirt map: {exc}")
            self._prior = None
            return
        mean, _ = self._particles.mean_and_covariance()
        try:
            replanner = Replanner(self._tours.planner(self._roadmap, grid, self._dock), self._d_max,
                                  self._confidence)
            first = replanner.start(expected, robot_xy=mean[:2])
        except (UnreachableError, ValueError) as exc:
            self.get_logger().error(f"cannot start the run yet: {exc}")
            return
        self._joint = JointFilter(self._particles, grid, expected, self._dirt_model, self._rng)
        self._replanner = replanner
        self._state = "running"
        self._send_route(first.tour.route_xy)
        self.get_logger().info(
            f"run started on the prior of {stamp_s:.1f} s: bounded dirt d_max {self._d_max:g} at "
            f"{self._confidence:g}: {len(first.policy)} cells ({len(first.unreachable)} unreachable), "
            f"{first.tour.length_m:.1f} m from ({mean[0]:.2f}, {mean[1]:.2f})")
        self._publish_status(self._running_status(len(first.policy), 0))
        if first.finished:
            self._finish()

    def _running_status(self, policy: int, held: int) -> str:
        changes = self._replanner.path_changes
        return f"running: {self._replans} replans, {changes} path changes, {policy} cells in the policy, {held} held"

    def _finish(self) -> None:
        self._state = "finished"
        self._send_route(np.empty((0, 2)))
        self._publish_belief()
        saved = self._save_belief()
        line = (f"finished: {self._replans} replans, {self._replanner.path_changes} path changes, every cell below "
                f"d_max {self._d_max:g} with confidence {self._confidence:g}, highest expected dirt "
                f"{self._joint.belief().max():.2f}" + (f"; belief saved to {saved}" if saved else ""))
        self.get_logger().info(line)
        self._publish_status(line)
        if self.finished is not None:
            # Exit a second later: the empty path (the follower's stop) and the status must reach their subscribers
            # before the publishers go (a test's probe once heard the last "running" status instead).
            self._exit_timer = self.create_timer(EXIT_DELAY_S, self._exit)

    def _exit(self) -> None:
        self._exit_timer.cancel()
        if not self.finished.done():
            self.finished.set_result(True)

    # --- outputs -------------------------------------------------------------------------------
    def _send_route(self, route_xy: np.ndarray) -> None:
        self._plan_pub.publish(route_path_msg(route_xy, self._frame, self.get_clock().now().to_msg()))
        self._route = Route(path_points(np.asarray(route_xy, float).tolist()))

    def _publish(self, stamp, odom) -> None:
        super()._publish(stamp, odom)
        if self._route is not None:       # the poses of the route the estimate has passed, in order
            self._route.steer(self._particles.mean_and_covariance()[0], self._tracking)

    def _publish_status(self, text: str) -> None:
        self._status_pub.publish(String(data=text))

    def _publish_belief(self) -> None:
        joint = self._joint
        g, belief = joint.grid, joint.belief()
        now_s = self.get_clock().now().nanoseconds * 1e-9
        start_s = self._prior[2] if self._prior else now_s
        self._belief_pub.publish(dirt_grid_msg(g, np.zeros(g.shape), belief, np.full(g.shape, np.nan), now_s,
                                               start_s, self._frame))
        cells = dirt_view_cells(belief, np.ones(g.shape, bool), self._d_max)
        self._view_pub.publish(occupancy_grid_msg(cells, g.resolution_m, (g.origin_x_m, g.origin_y_m), self._frame,
                                                  s_to_stamp(now_s)))

    def _save_belief(self) -> str | None:
        if not self._belief_file or self._joint is None:
            return None
        try:
            self._joint.save(self._belief_file)
        except (OSError, ValueError) as exc:
            self.get_logger().error(f"cannot write belief_file '{self._belief_file}': {exc}")
            return None
        return self._belief_file

    @property
    def _tracking(self) -> FollowerGains:
        return FollowerGains(tolerance_m=self._route_tolerance)

    def destroy_node(self):
        if self._joint is not None and self._state != "finished":
            saved = self._save_belief()
            if saved:
                self.get_logger().info(f"stopped before the end: belief saved to {saved}")
        if self._merged_readings:
            self.get_logger().info(f"{self._merged_readings} dirt readings were taken together with others (the "
                                   "node was behind)")
        super().destroy_node()


def _check_covers(dirt: GridGeometry, floor: GridGeometry) -> None:
    """The dirt map must lie on the map's floor: the same origin and extent (to half a map cell)."""
    tolerance = 0.5 * floor.resolution_m
    ours = (dirt.origin_x_m, dirt.origin_y_m, dirt.origin_x_m + dirt.width * dirt.resolution_m,
            dirt.origin_y_m + dirt.height * dirt.resolution_m)
    theirs = (floor.origin_x_m, floor.origin_y_m, floor.origin_x_m + floor.width * floor.resolution_m,
              floor.origin_y_m + floor.height * floor.resolution_m)
    if max(abs(a - b) for a, b in zip(ours, theirs)) > tolerance:
        raise ValueError("its grid ({:.2f}, {:.2f})-({:.2f}, {:.2f}) m is not the map's ({:.2f}, {:.2f})-({:.2f}, "
                         "{:.2f}) m".format(*ours, *theirs))


def main(args=None):
    return run_node(ReplanningLocalizerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
