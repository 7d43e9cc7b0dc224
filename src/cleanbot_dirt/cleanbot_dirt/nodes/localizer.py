"""localizer node: Monte Carlo localisation of a floor robot on an occupancy grid (thesis ch. 6 and 7; the
particle_filter and likelihood_field modules).

Subscribes map (nav_msgs/OccupancyGrid, latched), scan (sensor_msgs/LaserScan, sensor-data QoS), odom
(nav_msgs/Odometry: the odometry frame's pose of the base), /tf_static (where the laser sits on the base) and
initialpose (geometry_msgs/PoseWithCovarianceStamped in the map frame: re-initialise, as RViz's 2D Pose Estimate
and nav2_amcl take it). Publishes pose (PoseWithCovarianceStamped, map frame), particles (PoseArray) and the
map -> odom transform on /tf (REP-105: odom -> base stays the odometry's), each after a filter update.

A filter update runs on a scan once the odometry has moved update_min_d or turned update_min_a since the last
one (nav2_amcl's rule), or on the first scan after an initialisation: the particles move by the odometry between
the two scans' odometry poses (the odometry motion model, alpha1..alpha4 as the simulator's noise), are weighted
by the likelihood field and resampled when the effective sample size falls below resample_below x particles.
Where it differs from nav2_amcl: a fixed particle count (no KLD adaptation), resampling by the effective sample
size instead of resample_interval, the beams' likelihoods multiplied (likelihood_field), no recovery particles.
A scan's odometry pose is the odometry interpolated at its stamp (cleanbot_models.odometry_history): a scan that
arrives before the odometry of its time waits for it (the newest such scan; an older one waiting is dropped, as a
localiser that falls behind on a loaded machine must drop scans, not mix their times), a scan older than the kept
odometry is dropped. A break in the odometry (a jump faster than max_odom_speed_m_s, or its clock going back by
more than a second: a driver that reset its odometry, a bag played again) moves no particle: the next update
weighs the particles where they are and goes on from the new odometry.
Bad input (a scan of another size than its angles say, non-finite odometry, an initialpose in another frame or
with a covariance that is not positive semi-definite, a map with no cells or no occupied cell) is refused with its
reason and changes nothing. Ranges that are NaN, infinite, not positive or beyond the range carry no return.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose, PoseArray, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from cleanbot_dirt.convert import occupancy_from_msg
from cleanbot_dirt.likelihood_field import OCCUPIED_AT, LikelihoodField, RangeModel
from cleanbot_dirt.particle_filter import DEFAULT_PARTICLES, DEFAULT_RESAMPLE_BELOW, ParticleSet
from cleanbot_models.odometry_history import OdometryHistory, OutOfOrder
from cleanbot_models.odometry_motion_model import OdometryMotionModel
from cleanbot_models.planar import pose_to_xy_yaw, quaternion_of_yaw, wrap_angle
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import LATCHED, SENSOR_DATA_SUBSCRIPTION, TF_STATIC_SUBSCRIPTION
from cleanbot_tools.stamps import s_to_stamp, stamp_to_s
from cleanbot_tools.transforms import matrix_transform, planar_matrix, transform_to_matrix

# Odometry kept to find the pose at a scan's stamp (s). With 2 s and the nearest pose taken, a localiser that fell
# behind on a loaded machine took the oldest odometry for late scans and diverged (fresh-clone test run).
ODOMETRY_SPAN_S = 30.0


class LocalizerNode(GuardedNode):
    """The localiser; replanning_localizer extends it (its filter moves, weighs and resamples through _move,
    _weigh_scan, _resample and _replace_particles)."""

    def __init__(self, node_name: str = "localizer", **node_options):
        super().__init__(node_name, **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._count = p("particles", DEFAULT_PARTICLES, "number of particles (fixed; nav2_amcl adapts between "
                        "min_particles and max_particles)", (1, 1_000_000))
        alphas = [p(f"alpha{k}", default, meaning, (0.0, 10.0)) for k, default, meaning in (
            (1, 0.05, "rotation noise from rotation (the simulator's odom_alpha1)"),
            (2, 0.01, "rotation noise from translation"),
            (3, 0.05, "translation noise from translation"),
            (4, 0.01, "translation noise from rotation"))]
        try:
            self._motion = OdometryMotionModel.with_alphas(*alphas)
            self._range = RangeModel(
                z_hit=p("z_hit", 0.95, "weight of the Gaussian around the nearest obstacle", (0.0, 1.0)),
                z_rand=p("z_rand", 0.05, "weight of random measurements (z_hit + z_rand = 1)", (0.0, 1.0)),
                sigma_hit=p("sigma_hit", 0.2, "deviation of the Gaussian (m)", (1e-6, 10.0)),
                laser_max_range=p("laser_max_range", RangeModel.laser_max_range, "beams at or beyond this range "
                                  "carry no return (m)", (0.01, 1000.0)),
                laser_likelihood_max_dist=p("laser_likelihood_max_dist", 2.0, "distances to obstacles are capped "
                                            "here (m)", (0.01, 100.0)),
                max_beams=p("max_beams", 60, "beams of a scan used, evenly spread", (1, 100000)))
        except ValueError as exc:
            raise UserError(f"parameters: {exc}") from None
        self._min_d = p("update_min_d", 0.05, "translation (m) before a filter update", (0.0, 100.0))
        self._min_a = p("update_min_a", 0.1, "rotation (rad) before a filter update", (0.0, 10.0))
        self._resample_below = p("resample_below", DEFAULT_RESAMPLE_BELOW, "resample when the effective sample "
                                 "size is below this share of the particles", (0.0, 1.0))
        self._map_frame = p("global_frame_id", "map", "frame of the map and of the pose")
        self._odom_frame = p("odom_frame_id", "odom", "frame of the odometry")
        self._base_frame = p("base_frame_id", "base_link", "frame of the robot's base")
        max_speed = p("max_odom_speed_m_s", 5.0, "odometry moving faster than this between two messages is a "
                      "break (a reset), not motion", (0.01, 1000.0))
        self._tolerance_s = p("transform_tolerance", 0.1, "map -> odom is stamped this far past the scan (s)",
                              (0.0, 10.0))
        initial = [p(f"initial_pose_{axis}", 0.0, f"initial pose {axis} in the map frame") for axis in ("x", "y", "a")]
        spread = [p("initial_cov_xx", 0.25, "initial variance of x (m^2)", (0.0, 100.0)),
                  p("initial_cov_yy", 0.25, "initial variance of y (m^2)", (0.0, 100.0)),
                  p("initial_cov_aa", 0.07, "initial variance of the yaw (rad^2)", (0.0, 100.0))]
        self._seed = p("seed", 0, "seed of the particles' noise", (0, 2**31 - 1))
        self._rng = np.random.default_rng(self._seed)
        self._field: LikelihoodField | None = None
        self._particles = ParticleSet.gaussian(initial, np.diag(spread), self._count, self._rng)
        self._odometry = OdometryHistory(ODOMETRY_SPAN_S, max_speed)
        self._waiting_scan: LaserScan | None = None   # a scan newer than the newest odometry
        self._ignored: dict[str, int] = {}
        self._last_update_odom: tuple[float, float, float] | None = None   # odometry at the last scan update
        self._moved_to: tuple[float, float, float] | None = None    # odometry the particles were last moved to
        self._static: dict[str, np.ndarray] = {}
        self._updates = 0
        # Latched, as nav2_amcl's: a node that starts later (a path follower) gets the estimate at once.
        self._pose_pub = self.create_publisher(PoseWithCovarianceStamped, "pose", LATCHED)
        self._particles_pub = self.create_publisher(PoseArray, "particles", 10)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", 10)
        self.create_subscription(OccupancyGrid, "map", self._on_map, LATCHED)
        # Deep: odometry lost while the callbacks fall behind would leave only interpolation across the gap.
        self.create_subscription(Odometry, "odom", self._on_odom, 500)
        self.create_subscription(TFMessage, "/tf_static", self._on_tf_static, TF_STATIC_SUBSCRIPTION)
        self.create_subscription(PoseWithCovarianceStamped, "initialpose", self._on_initial_pose, 10)
        self.create_subscription(LaserScan, "scan", self._on_scan, SENSOR_DATA_SUBSCRIPTION)
        self.get_logger().info(f"{self._count} particles around ({initial[0]:.2f}, {initial[1]:.2f}, "
                               f"{initial[2]:.2f}); waiting for the map")

    # --- inputs --------------------------------------------------------------------------------
    def _on_map(self, msg: OccupancyGrid) -> None:
        info = msg.info
        try:
            occupancy, geometry = occupancy_from_msg(msg)
            if not (occupancy >= OCCUPIED_AT).any():
                raise ValueError("it has no occupied cell, nothing for the laser to match; the map before stays")
        except ValueError as exc:
            self.get_logger().error(f"ignored a map of {info.width}x{info.height} cells with {len(msg.data)} values: "
                                    f"{exc}")
            return
        self._field = LikelihoodField(occupancy, geometry, self._range)
        self.get_logger().info(f"map of {info.width}x{info.height} cells at {info.resolution:g} m")

    def _on_odom(self, msg: Odometry) -> None:
        pose = pose_to_xy_yaw(msg.pose.pose)
        if not all(math.isfinite(v) for v in pose):
            self.get_logger().error("ignored odometry with a non-finite pose")
            return
        try:
            broken = self._odometry.add(stamp_to_s(msg.header.stamp), pose)
        except OutOfOrder as exc:
            self._count_ignored("odometry older than the newest", str(exc))
            return
        except ValueError as exc:
            self.get_logger().error(f"ignored odometry: {exc}")
            return
        if broken is not None:
            self._last_update_odom = self._moved_to = None   # no motion across the break: the next update weighs
            self.get_logger().warning(f"odometry broke off ({broken}): the particles stay where they are and follow "
                                      "the odometry from here")
        self._on_new_odometry()

    def _on_new_odometry(self) -> None:
        """Odometry came: what waited for it can go on."""
        if self._waiting_scan is not None:
            self._update(self._waiting_scan)

    def _on_tf_static(self, msg: TFMessage) -> None:
        for t in msg.transforms:
            if t.header.frame_id == self._base_frame:
                self._static[t.child_frame_id] = transform_to_matrix(t.transform)

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        if msg.header.frame_id not in ("", self._map_frame):
            self.get_logger().error(f"ignored an initialpose in frame '{msg.header.frame_id}' (expected "
                                    f"'{self._map_frame}')")
            return
        mean = pose_to_xy_yaw(msg.pose.pose)
        full = np.asarray(msg.pose.covariance, float).reshape(6, 6)
        covariance = full[np.ix_([0, 1, 5], [0, 1, 5])]
        try:
            if not (all(math.isfinite(v) for v in mean) and np.isfinite(covariance).all()):
                raise ValueError("its pose or covariance is not finite")
            particles = ParticleSet.gaussian(mean, covariance, self._count, self._rng)
        except ValueError as exc:
            self.get_logger().error(f"ignored an initialpose: {exc}")
            return
        self._replace_particles(particles)
        self._last_update_odom = self._moved_to = None
        self.get_logger().info(f"re-initialised at ({mean[0]:.2f}, {mean[1]:.2f}, {mean[2]:.2f})")

    def _on_scan(self, msg: LaserScan) -> None:
        if self._field is None or not len(self._odometry):
            return
        count = len(msg.ranges)
        expected = int(round((msg.angle_max - msg.angle_min) / msg.angle_increment)) + 1 \
            if msg.angle_increment > 0 and math.isfinite(msg.angle_max - msg.angle_min) else -1
        if count == 0 or abs(expected - count) > 1:
            self.get_logger().error(f"ignored a scan of {count} ranges whose angles say {expected}")
            return
        if self._waiting_scan is not None:
            self._count_ignored("scans: a newer one came while it waited for its odometry")
        self._waiting_scan = msg
        self._update(msg)

    def _update(self, msg: LaserScan) -> None:
        """One filter update on the scan once the odometry at its stamp is known (module docstring)."""
        stamp_s = stamp_to_s(msg.header.stamp)
        odom = self._odometry.at(stamp_s)
        if odom is None:
            if stamp_s < self._odometry.oldest_s:
                self._waiting_scan = None
                self._count_ignored("scans older than the odometry kept")
            return          # else: its odometry has not come yet
        self._waiting_scan = None
        offset = self._laser_offset(msg.header.frame_id)
        if offset is None:
            return
        if self._last_update_odom is not None and not self._moved_enough(self._last_update_odom, odom):
            return
        self._move_to(odom)
        count = len(msg.ranges)
        angles = msg.angle_min + msg.angle_increment * np.arange(count)
        max_range = min(float(msg.range_max), self._range.laser_max_range) if msg.range_max > 0 else None
        ranges = np.asarray(msg.ranges, float)
        if max_range is not None:
            ranges = np.where(ranges >= max_range, np.inf, ranges)
        self._weigh_scan(self._field.scan_log_likelihood(self._particles.poses, ranges, angles, offset), ranges)
        self._resample()
        self._last_update_odom = odom
        self._updates += 1
        self._publish(msg.header.stamp, odom)

    # --- the filter (replanning_localizer's joint filter replaces these) -----------------------------
    def _move_to(self, odom) -> None:
        """Move the particles by the odometry since the pose they were last moved to (none after a start, an
        initialpose or a break: they stay)."""
        if self._moved_to is not None:
            self._move(self._moved_to, odom)
        self._moved_to = odom

    def _move(self, odom_from, odom_to) -> None:
        self._particles.predict(odom_from, odom_to, self._motion, self._rng)

    def _weigh_scan(self, log_likelihoods: np.ndarray, ranges: np.ndarray) -> None:
        """log_likelihoods of the particles for the scan of these ranges (beyond the range: inf)."""
        self._particles.weigh(log_likelihoods)

    def _resample(self) -> None:
        self._particles.resample_if_degenerate(self._rng, self._resample_below)

    def _replace_particles(self, particles: ParticleSet) -> None:
        self._particles = particles

    def _count_ignored(self, what: str, detail: str = "") -> None:
        """Input that comes late on a loaded machine: logged the first time, counted, reported at exit."""
        self._ignored[what] = self._ignored.get(what, 0) + 1
        if self._ignored[what] == 1:
            self.get_logger().warning(f"ignored {what}{': ' + detail if detail else ''} (further ones are counted, "
                                      "reported at exit)")

    # --- helpers -------------------------------------------------------------------------------
    def _laser_offset(self, frame: str) -> tuple[float, float, float] | None:
        if frame in ("", self._base_frame):
            return (0.0, 0.0, 0.0)
        matrix = self._static.get(frame)
        if matrix is None:
            return None
        return (float(matrix[0, 3]), float(matrix[1, 3]), math.atan2(matrix[1, 0], matrix[0, 0]))

    def _moved_enough(self, before, after) -> bool:
        return (math.hypot(after[0] - before[0], after[1] - before[1]) >= self._min_d
                or abs(wrap_angle(after[2] - before[2])) >= self._min_a)

    def _publish(self, stamp, odom) -> None:
        mean, covariance = self._particles.mean_and_covariance()
        estimate = PoseWithCovarianceStamped()
        estimate.header.stamp, estimate.header.frame_id = stamp, self._map_frame
        estimate.pose.pose = _pose(mean)
        full = np.zeros((6, 6))
        full[np.ix_([0, 1, 5], [0, 1, 5])] = covariance
        estimate.pose.covariance = full.ravel().tolist()
        self._pose_pub.publish(estimate)
        cloud = PoseArray()
        cloud.header = estimate.header
        cloud.poses = [_pose(q) for q in self._particles.poses]
        self._particles_pub.publish(cloud)
        # REP-105: map -> odom such that map -> odom -> base is the estimate; stamped a little ahead, as nav2_amcl
        # does, so that a listener's lookup at the scan's time finds it before the next update.
        map_from_odom = planar_matrix(*mean) @ np.linalg.inv(planar_matrix(*odom))
        future = s_to_stamp(stamp_to_s(stamp) + self._tolerance_s)
        self._tf_pub.publish(TFMessage(transforms=[matrix_transform(map_from_odom, future, self._map_frame,
                                                                    self._odom_frame)]))

    def destroy_node(self):
        dropped = "".join(f", ignored {n} {what}" for what, n in self._ignored.items())
        breaks = f", {self._odometry.breaks} odometry breaks" if self._odometry.breaks else ""
        self.get_logger().info(f"{self._updates} filter updates{dropped}{breaks}")
        super().destroy_node()


def _pose(xy_yaw) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y = float(xy_yaw[0]), float(xy_yaw[1])
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = quaternion_of_yaw(xy_yaw[2])
    return pose


def main(args=None):
    return run_node(LocalizerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
