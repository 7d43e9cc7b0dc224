"""The parameters of floor tours (roadmap, dock, speed, solver), declared alike by every node that plans cleaning
routes: cleaning_planner and replanning_localizer. One place, so that the two plan on the same roadmap with the
same names and defaults (config/cleaning_planner.yaml, config/replanning_localizer.yaml)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped

from cleanbot_dirt.cleaning_tours import CleaningTourPlanner
from cleanbot_dirt.floor_paths import FloorRoadmap, coarsened_occupancy
from cleanbot_models.grid import GridGeometry
from cleanbot_models.planar import pose_to_xy_yaw
from cleanbot_tools.parameters import declare


@dataclass(frozen=True)
class TourParameters:
    radius_m: float
    roadmap_resolution_m: float
    unknown_is_free: bool
    margin_m: float
    dock_xy: tuple[float, float]
    speed_m_s: float
    reach_m: float
    max_trials: int
    search_trials: int
    time_limit_s: float
    seed: int

    def roadmap(self, occupancy: np.ndarray, geometry: GridGeometry) -> FloorRoadmap:
        """The inflated roadmap of a received map (ValueError on a map it cannot plan on)."""
        factor = max(1, round(self.roadmap_resolution_m / geometry.resolution_m))
        return FloorRoadmap(*coarsened_occupancy(occupancy, geometry, factor), self.radius_m, self.unknown_is_free,
                            self.margin_m)

    def planner(self, roadmap: FloorRoadmap, dirt_grid: GridGeometry, dock_xy) -> CleaningTourPlanner:
        return CleaningTourPlanner(roadmap, dirt_grid, list(dock_xy), self.speed_m_s, self.reach_m,
                                   self.time_limit_s if self.time_limit_s > 0 else None, self.max_trials,
                                   self.search_trials, self.seed)


def declare_tour_parameters(node, seed: int | None = None) -> TourParameters:
    """seed: the node's own seed parameter where it has one for more than the solver (else 'seed' is declared)."""
    p = lambda *a, **k: declare(node, *a, **k)  # noqa: E731
    return TourParameters(
        radius_m=p("robot_radius_m", 0.17, "the map is inflated by this (Roomba 560: 0.17 m)", (0.0, 2.0)),
        roadmap_resolution_m=p("roadmap_resolution_m", 0.10, "plan on cells of about this size (a multiple of the "
                               "map's resolution; coarser plans faster)", (0.001, 1.0)),
        unknown_is_free=p("unknown_is_free", False, "may the robot drive through unknown cells"),
        margin_m=p("safety_margin_m", 0.05, "kept from obstacles beyond the radius (pose error, path following)",
                   (0.0, 1.0)),
        dock_xy=(p("dock_x", 0.3, "dock x in the map frame (m)"), p("dock_y", 1.0, "dock y in the map frame (m)")),
        speed_m_s=p("speed_m_s", 0.3, "driving speed that turns the tour's length into tau", (0.01, 5.0)),
        reach_m=p("reach_m", 0.08, "a cell is cleaned from a free place this close to its centre (the cleaning "
                  "unit's half width less half a cell's diagonal: it sweeps the whole cell)", (0.0, 2.0)),
        max_trials=p("max_trials", 10, "LKH trials for a plan's tour", (1, 100000)),
        search_trials=p("search_trials", 3, "LKH trials per tour of the bounded-time search", (1, 100000)),
        time_limit_s=p("solver_time_limit_s", 0.0, "bound on each tour's solve (0: none)", (0.0, 3600.0)),
        seed=p("seed", 0, "seed of the solver's random choices", (0, 2**31 - 1)) if seed is None else seed)


def dock_from_msg(msg: PoseStamped, frame: str) -> tuple[float, float]:
    """The dock's (x, y) from a dock_pose message; ValueError for non-finite values or another frame."""
    x, y, _ = pose_to_xy_yaw(msg.pose)
    if not (math.isfinite(x) and math.isfinite(y)) or msg.header.frame_id not in ("", frame):
        raise ValueError(f"ignored a dock pose ({x}, {y}) in frame '{msg.header.frame_id}' (needs finite values in "
                         f"'{frame}')")
    return (x, y)
