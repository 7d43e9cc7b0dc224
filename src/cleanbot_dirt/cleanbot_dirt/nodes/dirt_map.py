"""dirt_map node: learns the Poisson dirt map from dirt-sensor readings and the robot's pose (thesis Sec. 6.1.3).

Subscribes: dirt_sensor (cleanbot_msgs/DirtSensorReading), pose (geometry_msgs/PoseStamped, remap it to
the localisation or ground-truth pose). Publishes: dirt_map (cleanbot_msgs/DirtMap, latched).
Services: ~/export (cleanbot_msgs/ExportMap, kind "dirt_map"), ~/end_traversal (std_srvs/Trigger: the
robot has covered the environment once; the counts collected since the last one become samples of Eq. 6.6;
also done at exit). The map is loaded from and saved to
`map_file` (if set) so the estimate carries over between runs.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from std_srvs.srv import Trigger

from cleanbot_dirt.convert import dirt_map_to_msg
from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_models.cleaning_unit import CleaningUnit, covered_fraction
from cleanbot_models.grid import GridGeometry
from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_msgs.msg import DirtMap, DirtSensorReading
from cleanbot_msgs.srv import ExportMap
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import stamp_to_s


class DirtMapNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("dirt_map", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        resolution = p("resolution_m", 0.10, "edge length of a dirt-map cell", (0.01, 2.0))
        width = p("width_cells", 80, "cells along x", (1, 100000))
        height = p("height_cells", 60, "cells along y", (1, 100000))
        origin_x = p("origin_x_m", 0.0, "x of the corner of cell (0, 0) in the map frame", (-1e6, 1e6))
        origin_y = p("origin_y_m", 0.0, "y of the corner of cell (0, 0) in the map frame", (-1e6, 1e6))
        self._unit = CleaningUnit(p("cleaning_width_m", 0.30, "width of the cleaning unit", (0.01, 5.0)),
                                  p("cleaning_depth_m", 0.05, "depth of the cleaning unit along travel", (0.001, 5.0)),
                                  p("cleaning_offset_m", 0.0, "unit centre ahead of the robot centre", (-2.0, 2.0)))
        self._min_coverage = p("min_covered_fraction", 0.5,
                               "a cell counts as cleaned in a traversal when at least this fraction was passed over",
                               (0.0, 1.0))
        epsilon = p("epsilon_rate_per_s", 1e-6, "rate of cells that never showed dirt (Sec. 6.1.3)", (0.0, 1.0))
        self._frame_id = p("frame_id", "map", "frame of the dirt map")
        self._map_file = p("map_file", "", "load the map from here at start and save it at exit ('' = none)")
        period = p("publish_period_s", 1.0, "seconds between published dirt maps", (0.01, 3600.0))

        grid = GridGeometry(resolution, width, height, origin_x, origin_y)
        self._map = PoissonDirtMap(grid, epsilon)
        if self._map_file and Path(self._map_file).is_file():
            loaded = PoissonDirtMap.load(self._map_file)
            if loaded.grid != grid:
                raise UserError(f"map_file '{self._map_file}' has grid {loaded.grid}, the parameters say {grid}")
            self._map = loaded
            self.get_logger().info(f"loaded dirt map from {self._map_file} ({loaded.observed_cells()} cells learned)")

        self._poses: list[tuple[float, tuple[float, float, float]]] = []  # (stamp, pose) since the last reading
        self._start_s: float | None = None
        self._readings = 0
        self._traversals = 0
        self._total_count = 0
        self._publisher = self.create_publisher(DirtMap, "dirt_map", LATCHED)
        self.create_subscription(PoseStamped, "pose", self._on_pose, 50)
        self.create_subscription(DirtSensorReading, "dirt_sensor", self._on_reading, 50)
        self.create_service(ExportMap, "~/export", self._on_export)
        self.create_service(Trigger, "~/end_traversal", self._on_end_traversal)
        self.create_timer(period, self._publish)

    def _on_pose(self, msg: PoseStamped) -> None:
        stamp = stamp_to_s(msg.header.stamp)
        pose = pose_to_xy_yaw(msg.pose)
        if not np.isfinite(pose).all():
            self.get_logger().error("ignored a pose with NaN or infinite values")
            return
        if self._start_s is None:
            self._start_s = stamp
            latest = np.nanmax(self._map.last_cleaned_s, initial=-np.inf)
            if latest > stamp:
                # The clock restarted since the map was saved (a new simulation, say): the learned rates
                # still hold, the times of the last cleanings do not.
                self.get_logger().warning(f"time {stamp:.1f} s is before the map's last cleaning at {latest:.1f} s; "
                                          "keeping the learned rates and restarting every cell's clock")
                self._map.last_cleaned_s[:] = np.nan
        self._poses.append((stamp, pose))
        if len(self._poses) > 10000:  # no readings arrive: keep memory bounded
            self._poses = self._poses[-2:]

    def _on_reading(self, msg: DirtSensorReading) -> None:
        stamp = stamp_to_s(msg.header.stamp)
        begin = stamp - msg.interval_s
        path = [pose for t, pose in self._poses if begin - 1e-6 <= t <= stamp + 1e-6]
        self._poses = [(t, pose) for t, pose in self._poses if t >= stamp - 1e-6] or self._poses[-1:]
        if len(path) < 2:
            return  # no motion known for this interval
        rows, cols, fractions = covered_fraction(self._map.grid, self._unit, path)
        try:
            self._map.observe(rows, cols, fractions, float(msg.count), stamp)
        except ValueError as exc:
            self.get_logger().error(f"ignored dirt reading: {exc}")
            return
        self._readings += 1
        self._total_count += msg.count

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

    def _on_export(self, request: ExportMap.Request, response: ExportMap.Response):
        if request.kind not in ("dirt_map", ""):
            response.success, response.message = False, f"this node exports kind 'dirt_map', not '{request.kind}'"
            return response
        path = request.path or self._map_file
        if not path:
            response.success, response.message = False, "no path given and no map_file parameter set"
            return response
        self._map.save(path)
        response.success, response.message = (
            True,
            f"saved dirt map with {self._map.observed_cells()} learned cells to {path}",
        )
        return response

    def summary(self) -> str:
        rate = self._map.rate_per_s()
        learned = self._map.exposure_s > 0
        peak = float(rate[learned].max()) if learned.any() else 0.0
        cleaned = int(np.isfinite(self._map.last_cleaned_s).sum())
        return (f"{self._readings} dirt readings, {self._total_count} particles counted, {self._traversals} "
                f"traversals, {cleaned} cells cleaned, {int(learned.sum())} cells with a rate estimate, "
                f"highest rate {peak * 3600:.2f} particles/h")

    def destroy_node(self):
        if self._map.traversal_cells():
            self._end_traversal()
        self.get_logger().info(f"dirt map: {self.summary()}")
        if self._map_file:
            self._map.save(self._map_file)
            self.get_logger().info(f"saved dirt map to {self._map_file}")
        super().destroy_node()


def main(args=None):
    return run_node(DirtMapNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
