"""cleaning_planner node: plans cleaning runs on the learned Poisson dirt map (thesis Sec. 6.2).

Subscribes map (nav_msgs/OccupancyGrid, latched), dirt_map (cleanbot_msgs/DirtMap, from the dirt_map node) and
dock_pose (geometry_msgs/PoseStamped, latched, optional: it overrides the dock_x / dock_y parameters).
Offers ~/plan (cleanbot_msgs/PlanCleaning): the bounded-dirt or bounded-time policy, with the user's weights,
-> the chosen cells, the drive from the dock through them and back, and its duration tau at `speed_m_s`; or
"full_coverage": boustrophedon lanes over the whole reachable floor (or the request's regions), overlapping by
lane_overlap_m, from the dock and back (the traversals that learn the dirt map, and the systematic baseline).
Publishes the latest plan on plan (nav_msgs/Path, latched) and its cells on plan_cells
(visualization_msgs/MarkerArray, latched) for RViz; a path follower drives the path.

The map is inflated by robot_radius_m and planned on at roadmap_resolution_m (floor_paths); a cell is cleaned from
the nearest free place within reach_m of its centre. A request that cannot be planned (bad numbers, weights of the
wrong shape, no map or dirt map yet, a dock inside an obstacle, no reachable dirty cell, tau_max shorter than the
way to the first cell) is answered with success false and the reason; it changes nothing.
"""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from visualization_msgs.msg import MarkerArray

from cleanbot_dirt.cleaning_plan import (
    CleaningPlan,
    CleaningRequest,
    PlanningError,
    WeightedRegion,
    plan_cleaning,
    weights_from_regions,
)
from cleanbot_dirt.cleaning_policies import BOUNDED_TIME_SEARCHES
from cleanbot_dirt.cleaning_tours import CleaningTourPlanner
from cleanbot_dirt.convert import (
    cells_marker_array,
    dirt_arrays_from_msg,
    occupancy_from_msg,
    route_path_msg,
    weighted_regions_from_msgs,
)
from cleanbot_dirt.floor_paths import FloorRoadmap, UnreachableError
from cleanbot_dirt.nodes.tour_parameters import declare_tour_parameters, dock_from_msg
from cleanbot_msgs.msg import DirtMap
from cleanbot_msgs.srv import PlanCleaning
from cleanbot_tools.errors import UserError
from cleanbot_tools.guarded_node import GuardedNode
from cleanbot_tools.node_main import run_node
from cleanbot_tools.parameters import declare
from cleanbot_tools.qos import LATCHED

FULL_COVERAGE = "full_coverage"


class CleaningPlannerNode(GuardedNode):
    def __init__(self, **node_options):
        super().__init__("cleaning_planner", **node_options)
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self._tours = declare_tour_parameters(self)
        self._dock = list(self._tours.dock_xy)
        self._cleaning_width = p("cleaning_width_m", 0.30, "width of the cleaning unit (full coverage)", (0.01, 2.0))
        self._lane_overlap = p("lane_overlap_m", 0.025, "overlap of neighbouring full-coverage lanes", (0.0, 1.0))
        if self._lane_overlap >= self._cleaning_width:
            raise UserError(f"lane_overlap_m ({self._lane_overlap:g}) must be less than cleaning_width_m "
                            f"({self._cleaning_width:g})")
        self._search = p("bounded_time_search", "bisection", "how bounded time finds its cells: 'incremental' (the "
                         "thesis: a tour per added cell) or 'bisection' (the same cells in O(log n) tours)")
        if self._search not in BOUNDED_TIME_SEARCHES:
            raise UserError(f"parameter 'bounded_time_search' must be one of {', '.join(BOUNDED_TIME_SEARCHES)}, "
                            f"not '{self._search}'")
        self._frame = p("frame_id", "map", "frame of the map, the dirt map and the plan")
        self._map: tuple | None = None         # (occupancy, geometry) as received
        self._roadmap: FloorRoadmap | None = None
        self._dirt: tuple | None = None        # (geometry, expected, rate, stamp)
        self._planner: CleaningTourPlanner | None = None
        self._path_pub = self.create_publisher(Path, "plan", LATCHED)
        self._cells_pub = self.create_publisher(MarkerArray, "plan_cells", LATCHED)
        self.create_subscription(OccupancyGrid, "map", self._on_map, LATCHED)
        self.create_subscription(DirtMap, "dirt_map", self._on_dirt_map, LATCHED)
        self.create_subscription(PoseStamped, "dock_pose", self._on_dock, LATCHED)
        self.create_service(PlanCleaning, "~/plan", self._on_plan)
        self.get_logger().info(f"dock at ({self._dock[0]:.2f}, {self._dock[1]:.2f}); waiting for the map and the "
                               "dirt map")

    # --- inputs --------------------------------------------------------------------------------
    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            occupancy, geometry = occupancy_from_msg(msg)
            roadmap = self._tours.roadmap(occupancy, geometry)
        except ValueError as exc:
            self.get_logger().error(f"ignored the map: {exc}")
            return
        self._map, self._roadmap, self._planner = (occupancy, geometry), roadmap, None
        self.get_logger().info(f"map of {geometry.width}x{geometry.height} cells: {roadmap.node_count} free places "
                               f"at {roadmap.geometry.resolution_m:g} m")

    def _on_dirt_map(self, msg: DirtMap) -> None:
        try:
            dirt = dirt_arrays_from_msg(msg)
        except ValueError as exc:
            self.get_logger().error(f"ignored a dirt map: {exc}")
            return
        if self._dirt is None or self._dirt[0] != dirt[0]:
            self._planner = None
        self._dirt = dirt

    def _on_dock(self, msg: PoseStamped) -> None:
        try:
            x, y = dock_from_msg(msg, self._frame)
        except ValueError as exc:
            self.get_logger().error(str(exc))
            return
        if [x, y] != self._dock:
            self._dock, self._planner = [x, y], None
            self.get_logger().info(f"dock at ({x:.2f}, {y:.2f}) from dock_pose")

    # --- the service ---------------------------------------------------------------------------
    def _on_plan(self, request: PlanCleaning.Request, response: PlanCleaning.Response):
        try:
            plan, grid = self._plan(request)
        except (PlanningError, UnreachableError, ValueError) as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(f"refused a {request.policy or 'cleaning'} request: {exc}")
            return response
        stamp = self.get_clock().now().to_msg()
        tour = plan.tour
        response.success, response.message = True, plan.message
        response.cells = [int(row * grid.width + col) for row, col in tour.cells]
        response.path = route_path_msg(tour.route_xy, self._frame, stamp)
        response.length_m, response.duration_s = tour.length_m, tour.duration_s
        response.highest_dirt_left = plan.highest_left
        response.unreachable_cells = len(plan.unreachable)
        response.planning_time_s = plan.planning_time_s
        self._path_pub.publish(response.path)
        self._cells_pub.publish(cells_marker_array(grid, tour.cells, self._frame, stamp))
        self.get_logger().info(f"{plan.message}: {tour.length_m:.1f} m, tau {tour.duration_s:.1f} s, planned in "
                               f"{plan.planning_time_s:.2f} s")
        return response

    def _plan(self, request: PlanCleaning.Request):
        if self._roadmap is None:
            raise PlanningError("no map yet (waiting on the map topic)")
        if request.policy == FULL_COVERAGE:
            return self._full_coverage(request)
        if self._dirt is None:
            raise PlanningError("no dirt map yet (waiting on the dirt_map topic)")
        grid, expected, rate, _ = self._dirt
        weights = None
        if len(request.weights):
            if len(request.weights) != grid.width * grid.height:
                raise PlanningError(f"{len(request.weights)} weights for a dirt map of {grid.width} x {grid.height} "
                                    f"= {grid.width * grid.height} cells")
            weights = np.asarray(request.weights, float).reshape(grid.shape)
        regions = [WeightedRegion(*values) for values in weighted_regions_from_msgs(request.regions)]
        weights = weights_from_regions(grid, regions, weights)
        core = CleaningRequest(request.policy, float(request.d_max), float(request.tau_max),
                               float(request.confidence), bool(request.horizon), weights, self._search)
        core.check(grid)   # a bad request is refused before the planner is (re)built
        return plan_cleaning(core, expected, rate, self._tour_planner(grid)), grid

    def _tour_planner(self, grid) -> CleaningTourPlanner:
        if self._planner is None or self._planner.dirt_grid != grid:
            self._planner = self._tours.planner(self._roadmap, grid, self._dock)
        return self._planner

    def _full_coverage(self, request: PlanCleaning.Request):
        begin = time.perf_counter()
        roadmap = self._roadmap
        regions = [WeightedRegion(*values) for values in weighted_regions_from_msgs(request.regions)]
        area = None
        if regions:
            area = weights_from_regions(roadmap.geometry, regions, np.zeros(roadmap.geometry.shape)) > 0
        grid = self._dirt[0] if self._dirt is not None else roadmap.geometry
        tour, skipped = self._tour_planner(grid).full_coverage(self._cleaning_width - self._lane_overlap, area)
        message = (f"full coverage{' of the regions' if regions else ''}: lanes {self._cleaning_width:g} m wide, "
                   f"overlapping {self._lane_overlap:g} m" + (f" ({skipped} lanes unreachable)" if skipped else ""))
        return CleaningPlan(tour, (), 0.0, time.perf_counter() - begin, message), grid


def main(args=None):
    return run_node(CleaningPlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
