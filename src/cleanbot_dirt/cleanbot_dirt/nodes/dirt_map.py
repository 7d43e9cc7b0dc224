"""dirt_map node: learns the Poisson dirt map from dirt-sensor readings and the robot's pose (thesis Sec. 6.1.3),
or under localisation uncertainty from the localiser's particles (Sec. 6.3.1).

Subscribes: dirt_sensor (cleanbot_msgs/DirtSensorReading) and, by pose_source, either pose
(geometry_msgs/PoseStamped in frame_id, remap it to the localisation or ground-truth pose) or particles
(geometry_msgs/PoseArray in frame_id, the localizer's particle set after each filter update; every set counts as
equally weighted, as one is after resampling). Publishes: dirt_map (cleanbot_msgs/DirtMap, latched) and
dirt_map/grid (nav_msgs/OccupancyGrid, latched: the dirt expected now scaled to 0..100 by view_max_dirt, or by
the largest expected dirt when view_max_dirt is 0; -1 where the unit never passed), for RViz.
Services: ~/export (cleanbot_msgs/ExportMap, kind "dirt_map"), ~/end_traversal (std_srvs/Trigger: the
robot has covered the environment once; the counts collected since the last one become samples of Eq. 6.6;
also done at exit). The map is loaded from and saved to `map_file` (if set) so the estimate carries over between
runs: each cell keeps its clock, so the next run's first cleaning of it is a sample of Eq. 6.6 when that run's
clock continues this one's (sensor_paths and poisson_dirt_map say more).

Every reading is paired with the poses that cover its interval (sensor_paths.ReadingPaths): readings wait for
their poses, both queues are deep and are emptied at exit, so no reading is lost to the machine's load and the map
depends on the messages alone. A reading's count is shared among the cells by the floor the unit newly passed
over during its interval (as the simulator removes dirt, Eq. 7.4): standing still cleans nothing. A reading that
teaches nothing (a pose jump, a bad interval, no poses) is dropped, and the log says so once per kind of problem,
with counts (and the totals at exit). With particles, the count is split evenly over the particles and each
particle's share over the floor its own unit newly passed over (sensor_paths.swept_share; sensor_paths says how a
particle's path is found when the sets carry no ancestry); one pose is the case of one particle. A particle set
that is empty, holds a NaN or infinite pose or is in another frame is ignored with its reason and changes nothing.
When map_file cannot be written at exit, the map goes to a fallback file (dirt_map-<time>.npz under $ROS_LOG_DIR,
else the ROS log folder, else the temporary folder) and the log says where.
"""
from __future__ import annotations

import os
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cleanbot_dirt.convert import dirt_map_to_msg, dirt_view_msg, particles_to_xy_yaw
from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_dirt.sensor_paths import (
    BAD_POSE,
    POSE_ORDER,
    READING_GAP,
    Dropped,
    ReadingPaths,
    particle_offsets,
    swept_share,
)
from cleanbot_models.cleaning_unit import CleaningUnit
from cleanbot_models.grid import GridGeometry
from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_msgs.msg import DirtMap, DirtSensorReading
from cleanbot_msgs.srv import ExportMap
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare, declare_dirt_grid
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import stamp_to_s

# Deep enough for minutes of poses at a 50 Hz simulation running several times faster than real time while this
# node is busy: every pose and reading counts (the publishers are as deep: cleanbot_sim's vacuum_io).
QUEUE_DEPTH = 5000
# Particle sets come at the localizer's filter updates (every 5 cm or 0.1 rad of odometry), 500 poses each (28 kB):
# a queue of 500 holds a minute of them at 10 Hz (14 MB).
PARTICLES_QUEUE_DEPTH = 500
WRONG_FRAME = "pose in another frame"
PARTICLES_WRONG_FRAME = "particles in another frame"
BAD_PARTICLES = "bad particle set"
POSE_KINDS = (BAD_POSE, POSE_ORDER, WRONG_FRAME)
PARTICLE_KINDS = (PARTICLES_WRONG_FRAME, BAD_PARTICLES)
POSE_SOURCES = ("pose", "particles")


class DirtMapNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("dirt_map", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        grid = GridGeometry(*declare_dirt_grid(self))
        self._unit = CleaningUnit(p("cleaning_width_m", 0.30, "width of the cleaning unit", (0.01, 5.0)),
                                  p("cleaning_depth_m", 0.05, "depth of the cleaning unit along travel", (0.001, 5.0)),
                                  p("cleaning_offset_m", 0.0, "unit centre ahead of the robot centre", (-2.0, 2.0)))
        self._min_coverage = p("min_covered_fraction", 0.5,
                               "a cell counts as cleaned in a traversal when at least this fraction was passed over",
                               (0.0, 1.0))
        epsilon = p("epsilon_rate_per_s", 1e-6, "rate of cells that never showed dirt (Sec. 6.1.3)", (0.0, 1.0))
        max_speed = p("max_speed_m_s", 1.0, "the robot's top speed: a pose that moved faster between two stamps "
                      "jumped (relocalised), and the reading over it is a gap, no cells cleaned", (0.01, 100.0))
        max_rate = p("max_count_rate_per_s", 1e5, "a reading counting more particles per second than this is "
                     "rejected as a sensor fault", (1.0, 1e12))
        self._frame_id = p("frame_id", "map", "frame of the dirt map; poses and particle sets must be in it")
        self._map_file = p("map_file", "", "load the map from here at start and save it at exit ('' = none)")
        period = p("publish_period_s", 1.0, "seconds between published dirt maps", (0.01, 3600.0))
        self._pose_source = p("pose_source", "pose", "where the robot's pose comes from: 'pose' (PoseStamped on "
                              "pose) or 'particles' (the localizer's PoseArray on particles; each reading is split "
                              "evenly over the particles)")
        if self._pose_source not in POSE_SOURCES:
            raise UserError(f"parameter 'pose_source' must be 'pose' or 'particles', not '{self._pose_source}'")
        self._view_max_dirt = p("view_max_dirt", 0.0, "expected dirt (sensor counts) drawn as 100 in the "
                                "dirt_map/grid view, more saturates; 0: the largest expected dirt of the map at the "
                                "time",
                                (0.0, 1e12))

        self._map = PoissonDirtMap(grid, epsilon)
        if self._map_file and Path(self._map_file).is_file():
            loaded = PoissonDirtMap.load(self._map_file)
            if loaded.grid != grid:
                raise UserError(f"map_file '{self._map_file}' has grid {loaded.grid}, the parameters say {grid}")
            self._map = loaded
            self.get_logger().info(
                f"loaded dirt map from {self._map_file}: {loaded.observed_cells()} cells learned from "
                f"{int(loaded.sample_count.sum())} samples, {int(np.isfinite(loaded.last_cleaned_s).sum())} cells "
                f"with a clock, map time {loaded.time_s:.1f} s")
        if self._map_file and not _writable(self._map_file):
            self.get_logger().warning(f"map_file '{self._map_file}' is not writable; at exit the map goes to a "
                                      f"fallback file (the log will say where)")

        self._paths = ReadingPaths(max_speed, max_rate)
        self._start_s: float | None = None
        self._readings = 0
        self._traversals = 0
        self._total_count = 0
        self._problems: Counter[str] = Counter()
        self._publisher = self.create_publisher(DirtMap, "dirt_map", LATCHED)
        self._view_publisher = self.create_publisher(OccupancyGrid, "dirt_map/grid", LATCHED)
        deep = QoSProfile(depth=QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self._busy_s = 0.0     # time spent handling poses, particle sets and readings
        if self._pose_source == "pose":
            pose_input = (PoseStamped, "pose", self._on_pose, deep)
        else:
            pose_input = (PoseArray, "particles", self._on_particles,
                          QoSProfile(depth=PARTICLES_QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        self._inputs = []
        for msg_type, topic, callback, qos in (pose_input, (DirtSensorReading, "dirt_sensor", self._on_reading, deep)):
            timed = self._timed(callback)
            self._inputs.append((self.create_subscription(msg_type, topic, timed, qos), timed))
        self.create_service(ExportMap, "~/export", self._on_export)
        self.create_service(Trigger, "~/end_traversal", self._on_end_traversal)
        self.create_timer(period, self._publish)

    # --- inputs --------------------------------------------------------------------------------
    def _timed(self, callback):
        def timed(msg) -> None:
            began = time.perf_counter()
            try:
                callback(msg)
            finally:
                self._busy_s += time.perf_counter() - began
        return timed

    def _on_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self._frame_id:
            self._problem(Dropped(stamp_to_s(msg.header.stamp), WRONG_FRAME,
                                  f"pose in frame '{msg.header.frame_id}', the dirt map is in '{self._frame_id}'"),
                          "ignored")
            return
        stamp = stamp_to_s(msg.header.stamp)
        pose = pose_to_xy_yaw(msg.pose)
        if self._start_s is None and np.isfinite(stamp) and np.isfinite(pose).all():
            self._first_pose(stamp)
        self._take(self._paths.add_pose(stamp, pose))

    def _on_particles(self, msg: PoseArray) -> None:
        stamp = stamp_to_s(msg.header.stamp)
        if msg.header.frame_id != self._frame_id:
            self._problem(Dropped(stamp, PARTICLES_WRONG_FRAME, f"particles in frame '{msg.header.frame_id}', the "
                                                                f"dirt map is in '{self._frame_id}'"), "ignored")
            return
        try:
            mean, offsets = particle_offsets(particles_to_xy_yaw(msg))
        except ValueError as exc:    # no particles, or a NaN or infinite one
            self._problem(Dropped(stamp, BAD_PARTICLES, f"{len(msg.poses)} particles: {exc}"), "ignored")
            return
        if self._start_s is None and np.isfinite(stamp):
            self._first_pose(stamp)
        self._take(self._paths.add_pose(stamp, mean, offsets))

    def _first_pose(self, stamp: float) -> None:
        self._start_s = stamp
        latest = np.nanmax(self._map.last_cleaned_s, initial=-np.inf)
        if latest > stamp:
            # This run's clock does not continue the map's (a simulation started afresh, say): the times of the
            # last cleanings mean nothing now, the learned rates still hold.
            self.get_logger().warning(
                f"time {stamp:.1f} s is before the map's last cleaning at {latest:.1f} s: this run's clock does not "
                "continue the map's, so every cell's clock restarts (no sample from this run's first cleanings); "
                "keeping the learned rates. To learn across runs, continue the clock (the simulator: "
                "world_state_file)")
            self._map.restart_clocks()

    def _on_reading(self, msg: DirtSensorReading) -> None:
        self._take(self._paths.add_reading(stamp_to_s(msg.header.stamp), float(msg.interval_s), int(msg.count)))

    def _take(self, outcomes) -> None:
        for outcome in outcomes:
            if isinstance(outcome, Dropped):
                self._problem(outcome, "dropped")
                continue
            # Only the area the unit newly passed over in this interval gave up the dirt counted (the actuator
            # model, Eq. 7.4): a robot standing still cleans nothing more, however many readings it sends.
            swept = swept_share(self._map.grid, self._unit, outcome.poses, outcome.particles)
            if swept.rows.size == 0 and outcome.count > 0:
                self._problem(Dropped(outcome.stamp_s, "count without motion",
                                      f"{outcome.count} particles counted while the unit swept no new floor"),
                              "dropped")
                continue
            try:
                self._map.observe(swept.rows, swept.cols, swept.coverage, float(outcome.count), outcome.stamp_s,
                                  swept.share)
            except ValueError as exc:
                self._problem(Dropped(outcome.stamp_s, "rejected reading", str(exc)), "dropped")
                continue
            self._readings += 1
            self._total_count += outcome.count

    def _problem(self, dropped: Dropped, action: str) -> None:
        """Once per kind of problem a warning with the detail; then a line at 10, 100, ... and the totals at exit."""
        self._problems[dropped.kind] += 1
        count = self._problems[dropped.kind]
        what = "pose" if dropped.kind in POSE_KINDS else "particle set" if dropped.kind in PARTICLE_KINDS else "reading"
        if dropped.kind == READING_GAP:
            action, what = "before", "reading"
        if count == 1:
            gap = " (a gap: no cells cleaned)" if dropped.kind == "pose jump" else ""
            self.get_logger().warning(f"{dropped.kind}: {action} the {what} at {dropped.stamp_s:.3f} s{gap}: "
                                      f"{dropped.detail}; further ones are counted, not logged each")
        elif count in (10, 100, 1000, 10000, 100000):
            self.get_logger().warning(f"{dropped.kind}: {count} {what}s {action} so far (latest: {dropped.detail})")

    # --- traversals, publishing, files -----------------------------------------------------------
    def _end_traversal(self) -> str:
        touched = self._map.traversal_cells()
        sampled = self._map.end_traversal(self._min_coverage)
        self._traversals += 1
        text = f"traversal {self._traversals} ended: {touched} cells touched, {sampled} cells got a new dirt sample"
        self.get_logger().info(text)
        return text

    def _on_end_traversal(self, _request, response):
        response.success, response.message = True, self._end_traversal()
        return response

    def _publish(self) -> None:
        if self._start_s is None:
            return
        now_s = self.get_clock().now().nanoseconds * 1e-9
        self._publisher.publish(dirt_map_to_msg(self._map, now_s, self._start_s, self._frame_id))
        self._view_publisher.publish(dirt_view_msg(self._map, now_s, self._start_s, self._frame_id,
                                                   self._view_max_dirt))

    def _on_export(self, request: ExportMap.Request, response: ExportMap.Response):
        if request.kind not in ("dirt_map", ""):
            response.success, response.message = False, f"this node exports kind 'dirt_map', not '{request.kind}'"
            return response
        path = request.path or self._map_file
        if not path:
            response.success, response.message = False, "no path given and no map_file parameter set"
            return response
        try:
            self._map.save(path)
        except (OSError, ValueError) as exc:
            response.success, response.message = False, f"cannot write '{path}': {_reason(exc)}"
            self.get_logger().error(f"export failed, the map is kept in memory: {response.message}")
            return response
        response.success, response.message = (
            True,
            f"saved dirt map with {self._map.observed_cells()} learned cells to {path} ({self._progress()})",
        )
        return response

    def _progress(self) -> str:
        """'N dirt readings used, ..., dropped: <kind> <count>, ...' (readings lost upstream count as one per gap)."""
        dropped = ", ".join(f"{kind} {count}" for kind, count in sorted(self._problems.items())) or "none"
        return f"{self._readings} dirt readings used, {self._paths.pending} waiting for poses, dropped: {dropped}"

    def summary(self) -> str:
        rate = self._map.rate_per_s()
        learned = self._map.exposure_s > 0
        peak = float(rate[learned].max()) if learned.any() else 0.0
        cleaned = int(np.isfinite(self._map.last_cleaned_s).sum())
        return (f"{self._progress()}, {self._total_count} particles counted, "
                f"{self._traversals} traversals, {cleaned} cells cleaned, {int(learned.sum())} cells with a rate "
                f"estimate from {int(self._map.sample_count.sum())} samples, highest rate {peak * 3600:.2f} "
                f"particles/h; handling the {self._pose_source} and readings took {self._busy_s:.2f} s")

    def save_at_exit(self) -> Path | None:
        """Save to map_file, or to a fallback file when it cannot be written; returns where it went."""
        if not self._map_file:
            return None
        try:
            self._map.save(self._map_file)
            self.get_logger().info(f"saved dirt map to {self._map_file}")
            return Path(self._map_file)
        except (OSError, ValueError) as exc:
            first_error = _reason(exc)
        for folder in _fallback_folders():
            fallback = folder / f"dirt_map-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.npz"
            try:
                self._map.save(fallback)
            except (OSError, ValueError):
                continue
            self.get_logger().error(f"cannot write map_file '{self._map_file}' ({first_error}); saved the dirt map "
                                    f"to {fallback} instead: copy it to map_file to go on from it")
            return fallback
        self.get_logger().error(f"cannot write map_file '{self._map_file}' ({first_error}) nor any fallback "
                                "folder: the dirt map learned in this run is lost")
        return None

    def _drain_inputs(self) -> int:
        """Take the poses and readings delivered but not yet handled when the node stops (the executor stops
        spinning at the signal): a stop loses none of them. Returns how many."""
        taken = 0
        for subscription, callback in self._inputs:
            for _ in range(QUEUE_DEPTH):
                with subscription.handle:
                    message = subscription.handle.take_message(subscription.msg_type, subscription.raw)
                if message is None:
                    break
                self.guarded(callback, f"a message on '{subscription.topic_name}' at exit")(message[0])
                taken += 1
        return taken

    def destroy_node(self):
        self._drain_inputs()
        self._take(self._paths.flush())
        if self._map.traversal_cells():
            self._end_traversal()
        self.get_logger().info(f"dirt map: {self.summary()}")
        self.save_at_exit()
        super().destroy_node()


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".splitlines()[0]


def _writable(path: str) -> bool:
    """Whether a file can be created at path (its folder exists or can be made, and is writable)."""
    target = Path(path)
    if target.is_dir():
        return False
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        return False
    return not target.exists() or os.access(target, os.W_OK)


def _fallback_folders() -> list[Path]:
    folders = []
    if os.environ.get("ROS_LOG_DIR"):
        folders.append(Path(os.environ["ROS_LOG_DIR"]))
    folders.append(Path(os.environ.get("ROS_HOME", Path.home() / ".ros")) / "log")
    folders.append(Path(tempfile.gettempdir()))
    return folders


def main(args=None):
    return run_node(DirtMapNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
