"""One cleaning run planned: a policy of Sec. 6.2 (cleaning_policies) on the learned dirt map, its cells toured from
the dock (cleaning_tours). What the cleaning_planner node's service computes, without ROS."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cleanbot_dirt.cleaning_policies import (
    BOUNDED_TIME_SEARCHES,
    bounded_dirt_cells,
    bounded_time_cells,
    weighted_prediction,
)
from cleanbot_dirt.cleaning_tours import CleaningTour, CleaningTourPlanner
from cleanbot_models.grid import GridGeometry

POLICIES = ("bounded_dirt", "bounded_time")


class PlanningError(ValueError):
    """A request that cannot be planned, with the reason a user can act on."""


@dataclass(frozen=True)
class WeightedRegion:
    """A rectangle of the map frame whose cells get a weight (1.0 = 100 %, 3.0 = the thesis's 300 %)."""
    min_x_m: float
    min_y_m: float
    max_x_m: float
    max_y_m: float
    weight: float


@dataclass(frozen=True)
class CleaningRequest:
    policy: str                     # "bounded_dirt" or "bounded_time"
    d_max: float = 0.0              # bounded dirt: the largest dirt (particles) a cell may keep
    tau_max_s: float = 0.0          # bounded time: the run must take less than this
    confidence: float = 0.95        # 1 - delta
    horizon: bool = False           # bounded dirt: predict at t + tau instead of t
    weights: np.ndarray | None = None   # per cell, the dirt map's shape; None = 100 % everywhere
    search: str = "bisection"       # bounded time: how the cells are found (cleaning_policies.bounded_time_cells)

    def check(self, grid: GridGeometry) -> None:
        if self.policy not in POLICIES:
            raise PlanningError(f"unknown policy '{self.policy}' (one of {', '.join(POLICIES)})")
        if self.search not in BOUNDED_TIME_SEARCHES:
            raise PlanningError(f"unknown bounded-time search '{self.search}' (one of "
                                f"{', '.join(BOUNDED_TIME_SEARCHES)})")
        if not 0.0 < self.confidence < 1.0:
            raise PlanningError(f"the confidence 1 - delta must lie in (0, 1), got {self.confidence}")
        if self.policy == "bounded_dirt" and not (math.isfinite(self.d_max) and self.d_max >= 0):
            raise PlanningError(f"d_max must be a non-negative number, got {self.d_max}")
        if self.policy == "bounded_time" and not (math.isfinite(self.tau_max_s) and self.tau_max_s > 0):
            raise PlanningError(f"tau_max must be a positive number of seconds, got {self.tau_max_s}")
        if self.weights is not None:
            if np.shape(self.weights) != grid.shape:
                raise PlanningError(f"{np.size(self.weights)} weights for a dirt map of {grid.width} x {grid.height} "
                                    f"= {grid.width * grid.height} cells")
            if not (np.isfinite(self.weights).all() and (np.asarray(self.weights) >= 0).all()):
                raise PlanningError("weights must be finite and non-negative")


@dataclass(frozen=True)
class CleaningPlan:
    tour: CleaningTour
    unreachable: tuple[tuple[int, int], ...]   # chosen by the policy, but the robot cannot get there
    highest_left: float                         # the highest weighted expected dirt of a reachable cell not visited
    planning_time_s: float
    message: str


def weights_from_regions(grid: GridGeometry, regions, base: np.ndarray | None = None) -> np.ndarray | None:
    """Per-cell weights: base (1.0 where None), each region's weight on the cells whose centres lie inside it
    (later regions win). None when there is neither a base nor a region."""
    if base is None and not regions:
        return None
    weights = np.ones(grid.shape) if base is None else np.array(base, float).reshape(grid.shape)
    xs, ys = grid.cell_centres()
    for region in regions:
        values = (region.min_x_m, region.min_y_m, region.max_x_m, region.max_y_m, region.weight)
        if not all(math.isfinite(v) for v in values) or region.weight < 0:
            raise PlanningError(f"a weighted region needs finite corners and a non-negative weight, got {values}")
        if region.max_x_m <= region.min_x_m or region.max_y_m <= region.min_y_m:
            raise PlanningError(f"a weighted region needs max > min on both axes, got {values[:4]}")
        inside = (xs >= region.min_x_m) & (xs <= region.max_x_m) & (ys >= region.min_y_m) & (ys <= region.max_y_m)
        weights[inside] = region.weight
    return weights


def plan_cleaning(request: CleaningRequest, expected: np.ndarray, rate_per_s: np.ndarray,
                  planner: CleaningTourPlanner) -> CleaningPlan:
    """The cells the request's policy chooses on the dirt map (expected dirt now and the learned rates, both of the
    planner's dirt grid), toured from the dock. Raises PlanningError with the reason when nothing can be planned."""
    begin = time.perf_counter()
    grid = planner.dirt_grid
    request.check(grid)
    expected, rate_per_s = np.asarray(expected, float), np.asarray(rate_per_s, float)
    for name, values in (("expected dirt", expected), ("rates", rate_per_s)):
        if values.shape != grid.shape or not np.isfinite(values).all() or (values < 0).any():
            raise PlanningError(f"the dirt map's {name} must be {grid.width} x {grid.height} finite, non-negative "
                                "values")
    weighted = weighted_prediction(expected, request.weights)
    left = weighted.copy()   # what stays behind in the cells the robot can reach
    if request.policy == "bounded_dirt":
        cells = bounded_dirt_cells(expected, request.d_max, request.confidence, request.weights, rate_per_s,
                                   tour_duration_s=lambda c: planner.duration_s(planner.reachable(c)[0]),
                                   horizon=request.horizon)
        cells, unreachable = planner.reachable(cells)
        if unreachable and not cells:
            raise PlanningError(f"none of the {len(unreachable)} cells above d_max {request.d_max:g} can be reached "
                                "from the dock")
        tour = planner.tour(cells)
        for row, col in unreachable:
            left[row, col] = 0.0
        message = (f"bounded dirt d_max {request.d_max:g} at {request.confidence:.0%}: {len(cells)} cells"
                   + (f" ({len(unreachable)} unreachable left out)" if unreachable else ""))
    else:
        reachable_mask = np.zeros(grid.shape, bool)
        dirty = np.argwhere(weighted > 0)
        ok, unreachable_all = planner.reachable([tuple(c) for c in dirty])
        for row, col in ok:
            reachable_mask[row, col] = True
        if not ok:
            raise PlanningError("no reachable cell has any expected dirt" if len(dirty) else
                                "no cell has any expected dirt: nothing to clean")
        weights = np.where(reachable_mask, 1.0 if request.weights is None else request.weights, 0.0)
        left[~reachable_mask] = 0.0
        cells, _, _ = bounded_time_cells(expected, request.tau_max_s, planner.duration_s, weights, request.search)
        if not cells:
            first = max(ok, key=lambda c: weighted[c])
            needed = planner.tour([first]).duration_s
            raise PlanningError(f"tau_max {request.tau_max_s:g} s is shorter than the way to the dirtiest reachable "
                                f"cell and back ({needed:.1f} s)")
        tour = planner.tour(cells)
        while tour.duration_s >= request.tau_max_s and len(cells) > 1:
            # The final solve starts from the search's tours, so it is rarely longer; if it is, the bound wins.
            cells = cells[:-1]
            tour = planner.tour(cells)
        if tour.duration_s >= request.tau_max_s:
            raise PlanningError(f"tau_max {request.tau_max_s:g} s is shorter than the way to the dirtiest reachable "
                                f"cell and back ({tour.duration_s:.1f} s)")
        unreachable = []
        message = (f"bounded time tau_max {request.tau_max_s:g} s: {len(cells)} cells in {tour.duration_s:.1f} s"
                   + (f" ({len(unreachable_all)} dirty cells unreachable)" if unreachable_all else ""))
    for row, col in tour.cells:
        left[row, col] = 0.0
    return CleaningPlan(tour, tuple(unreachable), float(left.max()), time.perf_counter() - begin, message)
