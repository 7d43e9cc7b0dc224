"""Cleaning runs of Sec. 6.2 on the floor: tours from the dock through dirt-map cells and back.

A cell (row, col) of the dirt map is visited at its centre, or, where the inflated map keeps the robot's centre
away from it (along a wall), at the nearest free place within `reach_m`. The default, 0.08 m, is the cleaning
unit's half width (0.15 m) less half a 0.10 m cell's diagonal: turning there, the unit sweeps the whole cell; cells
farther from every free place are reported unreachable (a wider reach cleaned only part of such cells: in the main
job one kept 10 particles of its 25). The legs cost their shortest collision-free lengths on the
roadmap (floor_paths), the order is the solver layer's (cleanbot_coverage.tsp, the one TSP layer), and the run
takes length / speed: rotation is ignored, as in the thesis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cleanbot_coverage.tsp import solve_tsp
from cleanbot_dirt.floor_paths import FloorRoadmap, UnreachableError, coverage_lanes, coverage_path, simplify_polyline
from cleanbot_models.grid import GridGeometry

Cell = tuple[int, int]
# Tours through more stops than this skip LKH's subgradient ascent (backends.lkh_tour).
SUBGRADIENT_MAX_NODES = 200


@dataclass(frozen=True)
class CleaningTour:
    cells: tuple[Cell, ...]      # the dirt-map cells in the order visited
    length_m: float
    duration_s: float
    route_xy: np.ndarray         # (n, 2) corner points of the drive, dock first and last


class CleaningTourPlanner:
    """Tours through dirt-map cells on one roadmap from one dock. Warm-starts every tour from the previous one
    (the bounded-time policy solves one tour per added cell, each a small change of the last)."""

    def __init__(self, roadmap: FloorRoadmap, dirt_grid: GridGeometry, dock_xy, speed_m_s: float,
                 reach_m: float = 0.08, solver_time_limit_s: float | None = None, max_trials: int = 10,
                 search_trials: int = 3, seed: int = 0, start_snap_m: float = 0.3):
        if not (math.isfinite(speed_m_s) and speed_m_s > 0):
            raise ValueError(f"the speed must be a positive number of m/s, got {speed_m_s}")
        self.roadmap, self.dirt_grid, self.speed_m_s = roadmap, dirt_grid, float(speed_m_s)
        self.reach_m, self.solver_time_limit_s, self.seed = float(reach_m), solver_time_limit_s, seed
        self.start_snap_m = float(start_snap_m)
        # LKH's trials per tour, and per tour of the bounded-time search (each warm-started from the last).
        self.max_trials, self.search_trials = int(max_trials), int(search_trials)
        try:
            # Within a roadmap cell: a dock given to the centimetre may fall in the next (inflated) cell.
            self.dock_node = roadmap.node_at(float(dock_xy[0]), float(dock_xy[1]),
                                             snap_m=roadmap.geometry.resolution_m)
        except UnreachableError as exc:
            raise UnreachableError(f"the dock is not a place the robot can stand: {exc}") from None
        self._rows: dict[int, tuple[np.ndarray, np.ndarray]] = {}   # node -> (lengths, predecessors) from it
        self._cell_nodes: dict[Cell, int | None] = {}
        self._last_order: list[Cell] = []
        self._prepare([self.dock_node])

    # --- cells <-> roadmap --------------------------------------------------------------------
    def node_of_cell(self, cell: Cell) -> int | None:
        """The roadmap node the robot visits cell at; None where no reachable place is within reach_m."""
        if cell not in self._cell_nodes:
            row, col = cell
            g = self.dirt_grid
            x = g.origin_x_m + (col + 0.5) * g.resolution_m
            y = g.origin_y_m + (row + 0.5) * g.resolution_m
            try:
                node = self.roadmap.node_at(x, y, snap_m=self.reach_m)
            except UnreachableError:
                node = None
            if node is not None and not np.isfinite(self._rows[self.dock_node][0][node]):
                node = None   # free, but not connected to the dock
            self._cell_nodes[cell] = node
        return self._cell_nodes[cell]

    def reachable(self, cells) -> tuple[list[Cell], list[Cell]]:
        """(cells the robot can clean from the dock, cells it cannot)."""
        ok, not_ok = [], []
        for cell in cells:
            (ok if self.node_of_cell(cell) is not None else not_ok).append(cell)
        return ok, not_ok

    def _prepare(self, nodes) -> None:
        missing = sorted({int(n) for n in nodes} - self._rows.keys())
        if missing:
            paths = self.roadmap.shortest_paths(missing)
            for k, node in enumerate(missing):
                self._rows[node] = (paths.lengths_m[k], paths.predecessors[k])

    # --- tours --------------------------------------------------------------------------------
    def tour(self, cells, max_trials: int | None = None, start_xy=None) -> CleaningTour:
        """The short tour from the dock through every cell (all reachable: see `reachable`) and back, with
        max_trials LKH trials (default: the planner's). With start_xy (a replanned run, thesis Sec. 7.2.2: the
        robot's position, snapped to the nearest free place within start_snap_m) the run starts there instead and
        ends at the dock."""
        cells = [tuple(int(v) for v in c) for c in cells]
        first = self.dock_node if start_xy is None else self.start_node(start_xy)
        nodes = [first]
        for cell in cells:
            node = self.node_of_cell(cell)
            if node is None:
                raise UnreachableError(f"cell {cell} cannot be reached from the dock")
            nodes.append(node)
        # Cells visited at one roadmap node are one stop (1139 cells are 968 nodes on the apartment): the tour is
        # solved over the distinct nodes, the first one's first, and each stop takes its cells in the order given.
        stops = list(dict.fromkeys(nodes + [self.dock_node]))
        if len(stops) == 1:
            here = self.roadmap.node_xy([first])
            return CleaningTour(tuple(cells), 0.0, 0.0, np.vstack([here, here]))
        stop_of = {node: k for k, node in enumerate(stops)}
        dock = stop_of[self.dock_node]
        self._prepare(stops)
        lengths = np.stack([self._rows[a][0] for a in stops])[:, stops]
        lengths = np.minimum(lengths, lengths.T)   # Dijkstra's lengths are symmetric up to rounding
        costs = lengths.copy()
        if dock != 0:
            # A path from the start to the dock is the closed tour that must use the edge dock - start: every
            # other edge at either end costs a penalty larger than any tour, that one nothing.
            penalty = 2.0 * float(lengths.sum()) + 1.0
            costs[[0, dock], :] += penalty
            costs[:, [0, dock]] += penalty
            costs[0, dock] = costs[dock, 0] = 0.0
        node_of = dict(zip(cells, nodes[1:]))
        warm = list(dict.fromkeys([0] + [stop_of[node_of[c]] for c in self._last_order if c in node_of]))
        # LKH's subgradient ascent costs seconds on a thousand cells for tours a few tenths of a percent shorter.
        solved = solve_tsp(costs, closed=True, start=0, initial_tour=warm, max_trials=max_trials or self.max_trials,
                           time_limit_s=self.solver_time_limit_s, seed=self.seed,
                           subgradient=len(stops) <= SUBGRADIENT_MAX_NODES)
        order = [0, *(k for k in solved.order if k != 0)]
        if dock != 0:
            if order[1] == dock:                  # the tour set out along the forced edge: drive it the other way
                order = [0, *order[:0:-1]]
            path = order                           # ... -> dock; the forced edge back to the start is not driven
            if path[-1] != dock:                   # a heuristic that missed the forced edge: end at the dock anyway
                path = [k for k in order if k != dock] + [dock]
        else:
            path = [*order, 0]
        length = float(sum(lengths[a, b] for a, b in zip(path[:-1], path[1:])))
        cells_at: dict[int, list[Cell]] = {}
        for cell, node in node_of.items():
            cells_at.setdefault(stop_of[node], []).append(cell)
        self._last_order = [cell for k in order for cell in cells_at.get(k, [])]
        return CleaningTour(tuple(self._last_order), length, length / self.speed_m_s,
                            self._route([stops[k] for k in path]))

    def away_and_back(self, xy, distance_m: float) -> CleaningTour:
        """From the robot's position to the reachable place nearest to distance_m away, then to the dock: a robot
        standing (at the dock) on cells it must clean again drives off them and back over them."""
        start = self.start_node(xy)
        self._prepare([start])
        lengths = self._rows[start][0]
        here = self.roadmap.node_xy([start])[0]
        away = np.linalg.norm(self.roadmap.node_xy(np.arange(self.roadmap.node_count)) - here, axis=1)
        candidates = np.flatnonzero(np.isfinite(lengths) & (away >= distance_m))
        if not len(candidates):
            raise UnreachableError(f"no place the robot can reach {distance_m:g} m from ({xy[0]:.2f}, {xy[1]:.2f})")
        target = int(candidates[np.argmin(lengths[candidates])])
        stops = [start, target, self.dock_node]
        self._prepare(stops)
        length = float(self._rows[start][0][target] + self._rows[target][0][self.dock_node])
        return CleaningTour((), length, length / self.speed_m_s, self._route(stops))

    def start_node(self, xy) -> int:
        """The roadmap node a replanned run starts at: the free place at the robot's position, or the nearest one
        within start_snap_m (a position estimate beside a wall falls in the inflated band)."""
        try:
            return self.roadmap.node_at(float(xy[0]), float(xy[1]), snap_m=self.start_snap_m)
        except UnreachableError as exc:
            raise UnreachableError(f"the robot's position is not a place it can drive from: {exc}") from None

    def full_coverage(self, lane_spacing_m: float, area: np.ndarray | None = None) -> tuple[CleaningTour, int]:
        """The boustrophedon run from the dock over every free place (of `area`, a mask of the roadmap's grid) and
        back (floor_paths), and the number of lanes it cannot reach."""
        dock = self.roadmap.node_xy([self.dock_node])[0]
        route, skipped = coverage_path(self.roadmap, dock, coverage_lanes(self.roadmap, lane_spacing_m, area))
        length = float(np.linalg.norm(np.diff(route, axis=0), axis=1).sum())
        return CleaningTour((), length, length / self.speed_m_s, route), skipped

    def duration_s(self, cells) -> float:
        """tau of the run through cells (the bounded-time policy's tour_duration_s), a cheap warm-started solve."""
        return self.tour(cells, max_trials=self.search_trials).duration_s

    def _route(self, stops: list[int]) -> np.ndarray:
        points = [self.roadmap.node_xy([stops[0]])]
        for a, b in zip(stops[:-1], stops[1:]):
            if a == b:
                continue
            lengths, predecessors = self._rows[a]
            nodes = [b]
            while nodes[-1] != a:
                nodes.append(int(predecessors[nodes[-1]]))
            points.append(self.roadmap.node_xy(nodes[::-1][1:]))
        route = np.vstack(points)
        if len(route) == 1:
            route = np.vstack([route, route])
        return simplify_polyline(route)
