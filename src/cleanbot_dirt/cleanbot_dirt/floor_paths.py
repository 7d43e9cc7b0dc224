"""Where the vacuum robot can drive, and how: the one roadmap of shortest collision-free floor paths of cleanbot.

The occupancy grid (nav_msgs/OccupancyGrid values) is inflated by the robot's radius and a safety margin: a cell is
free for the robot's centre when the nearest obstacle cell's centre is farther than radius + margin + half a cell's
diagonal (the farthest the obstacle cell's corner can reach towards it). The margin is for what the robot does not
know exactly: its pose estimate (1-2 cm on the simulator) and how closely it follows a path (the follower counts a
pose reached within 5 cm). Free cells form an 8-connected graph whose edges are the moves between cell centres
(a diagonal only when both cells beside it are free, so no path cuts an obstacle's corner); shortest paths are
Dijkstra's on it (scipy.sparse.csgraph). The cleaning tours of Sec. 6.2 cost their legs by these lengths, and the
full-coverage plan (boustrophedon lanes, `coverage_lanes`) joins its lanes with these paths.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from cleanbot_dirt.likelihood_field import OCCUPIED_AT, UNKNOWN
from cleanbot_models.grid import GridGeometry

# The 8 moves between neighbouring cells: (d_row, d_col), diagonals last.
_MOVES = ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


class UnreachableError(ValueError):
    """A place the robot cannot reach on the inflated grid."""


@dataclass(frozen=True)
class ShortestPaths:
    """Dijkstra's result from some source nodes: lengths (m) to every node and the predecessors along the paths."""
    sources: tuple[int, ...]
    lengths_m: np.ndarray        # (len(sources), nodes); inf where unreachable
    predecessors: np.ndarray     # (len(sources), nodes); -9999 at the source and where unreachable


class FloorRoadmap:
    """The free cells of an inflated occupancy grid and the shortest paths between them (a node = a free cell)."""

    def __init__(self, occupancy: np.ndarray, geometry: GridGeometry, robot_radius_m: float,
                 unknown_is_free: bool = False, margin_m: float = 0.0):
        occupancy = np.asarray(occupancy)
        if occupancy.shape != geometry.shape:
            raise ValueError(f"the occupancy array is {occupancy.shape}, the grid {geometry.shape}")
        if not (math.isfinite(robot_radius_m) and robot_radius_m >= 0):
            raise ValueError(f"the robot radius must be a non-negative number of metres, got {robot_radius_m}")
        if not (math.isfinite(margin_m) and margin_m >= 0):
            raise ValueError(f"the safety margin must be a non-negative number of metres, got {margin_m}")
        obstacle = occupancy >= OCCUPIED_AT
        if not unknown_is_free:
            obstacle |= occupancy == UNKNOWN
        if obstacle.all():
            raise ValueError("the map has no free cell (all occupied or unknown)")
        self.geometry = geometry
        self.robot_radius_m = float(robot_radius_m)
        res = geometry.resolution_m
        clearance_m = ndimage.distance_transform_edt(~obstacle) * res - 0.5 * math.sqrt(2.0) * res
        self.free = (~obstacle) & (clearance_m > robot_radius_m + margin_m)
        if not self.free.any():
            raise ValueError(f"no cell of the map is free for a robot of radius {robot_radius_m:g} m")
        self._node_of_cell = np.full(geometry.shape, -1, dtype=np.int64)
        rows, cols = np.nonzero(self.free)
        self._node_of_cell[rows, cols] = np.arange(len(rows))
        self.node_rows, self.node_cols = rows, cols
        self.graph = self._graph()
        # For every cell, the nearest free cell (for snapping places that lie in inflated space).
        _, nearest = ndimage.distance_transform_edt(~self.free, return_indices=True)
        self._nearest_free = nearest

    @property
    def node_count(self) -> int:
        return len(self.node_rows)

    def _graph(self) -> csr_matrix:
        height, width = self.geometry.shape
        res = self.geometry.resolution_m
        sources, targets, lengths = [], [], []
        for d_row, d_col in _MOVES:
            rows, cols = self.node_rows + d_row, self.node_cols + d_col
            inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
            ok = inside.copy()
            ok[inside] = self.free[rows[inside], cols[inside]]
            if d_row and d_col:   # a diagonal move needs both cells beside it free
                sides = ((self.node_rows + d_row, self.node_cols), (self.node_rows, self.node_cols + d_col))
                for side_row, side_col in sides:
                    ok[ok] &= self.free[side_row[ok], side_col[ok]]
            sources.append(np.nonzero(ok)[0])
            targets.append(self._node_of_cell[rows[ok], cols[ok]])
            lengths.append(np.full(int(ok.sum()), res * math.hypot(d_row, d_col)))
        n = self.node_count
        return csr_matrix((np.concatenate(lengths), (np.concatenate(sources), np.concatenate(targets))), shape=(n, n))

    # --- places <-> nodes ---------------------------------------------------------------------
    def node_at(self, x_m: float, y_m: float, snap_m: float = 0.0) -> int:
        """The node of the free cell containing (x, y), or of the nearest free cell within snap_m of it."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise UnreachableError(f"({x_m}, {y_m}) is not a finite place")
        row, col = (int(v) for v in self.geometry.cell_of(x_m, y_m))
        if not self.geometry.contains(row, col):
            raise UnreachableError(f"({x_m:.2f}, {y_m:.2f}) lies outside the map")
        near_row, near_col = self._nearest_free[0][row, col], self._nearest_free[1][row, col]
        gap_m = math.hypot(near_row - row, near_col - col) * self.geometry.resolution_m
        if gap_m > snap_m + 1e-9:
            raise UnreachableError(f"({x_m:.2f}, {y_m:.2f}) is {gap_m:.2f} m from the nearest place the robot's "
                                   f"centre may be (robot radius {self.robot_radius_m:g} m)")
        return int(self._node_of_cell[near_row, near_col])

    def node_xy(self, nodes) -> np.ndarray:
        """(n, 2) cell-centre coordinates (m, map frame) of nodes."""
        nodes = np.asarray(nodes, dtype=np.int64)
        res = self.geometry.resolution_m
        return np.column_stack([self.geometry.origin_x_m + (self.node_cols[nodes] + 0.5) * res,
                                self.geometry.origin_y_m + (self.node_rows[nodes] + 0.5) * res])

    # --- shortest paths -----------------------------------------------------------------------
    def shortest_paths(self, sources) -> ShortestPaths:
        """Lengths and predecessors of the shortest paths from each source node to every node."""
        sources = tuple(int(s) for s in sources)
        lengths, predecessors = dijkstra(self.graph, directed=False, indices=list(sources),
                                         return_predecessors=True)
        return ShortestPaths(sources, np.atleast_2d(lengths), np.atleast_2d(predecessors))

    def path_nodes(self, paths: ShortestPaths, source_row: int, target: int) -> list[int]:
        """The nodes from paths.sources[source_row] to target (both included)."""
        if not np.isfinite(paths.lengths_m[source_row, target]):
            raise UnreachableError(f"node {target} cannot be reached from node {paths.sources[source_row]}")
        nodes = [int(target)]
        predecessors = paths.predecessors[source_row]
        while nodes[-1] != paths.sources[source_row]:
            nodes.append(int(predecessors[nodes[-1]]))
        return nodes[::-1]


def coarsened_occupancy(occupancy: np.ndarray, geometry: GridGeometry, factor: int) -> tuple[np.ndarray, GridGeometry]:
    """The occupancy grid in cells of factor x factor cells: occupied where any part is, unknown where any part is
    unknown and none occupied, free otherwise (a coarser roadmap plans much faster and never cuts an obstacle)."""
    if factor < 1:
        raise ValueError(f"the coarsening factor must be at least 1, got {factor}")
    occupancy = np.asarray(occupancy)
    if factor == 1:
        return occupancy, geometry
    height, width = -(-geometry.height // factor), -(-geometry.width // factor)
    padded = np.full((height * factor, width * factor), UNKNOWN, dtype=np.int16)
    padded[:geometry.height, :geometry.width] = occupancy
    blocks = padded.reshape(height, factor, width, factor)
    occupied = (blocks >= OCCUPIED_AT).any(axis=(1, 3))
    unknown = (blocks == UNKNOWN).any(axis=(1, 3))
    coarse = np.where(occupied, 100, np.where(unknown, UNKNOWN, 0)).astype(np.int8)
    return coarse, GridGeometry(geometry.resolution_m * factor, width, height, geometry.origin_x_m, geometry.origin_y_m)


def simplify_polyline(points: np.ndarray) -> np.ndarray:
    """The corners of a polyline of grid moves: points where the direction changes, and both ends."""
    points = np.asarray(points, float)
    if len(points) <= 2:
        return points
    steps = np.diff(points, axis=0)
    turns = np.any(np.abs(np.diff(steps, axis=0)) > 1e-9, axis=1)
    keep = np.concatenate([[True], turns, [True]])
    return points[keep]


def coverage_lanes(roadmap: FloorRoadmap, lane_spacing_m: float, area: np.ndarray | None = None) -> list[np.ndarray]:
    """The lanes of a boustrophedon full-coverage plan: straight runs along x through the free cells (of `area`
    only, a mask of the roadmap's grid, when given), one every lane_spacing_m in y (the cleaning unit's width less
    the lanes' overlap) from the lowest free row, plus one on the highest free row, each a (2, 2) array of its end
    points; the direction alternates lane by lane. `coverage_path` joins them."""
    if not (math.isfinite(lane_spacing_m) and lane_spacing_m > 0):
        raise ValueError(f"the lane spacing must be a positive number of metres, got {lane_spacing_m}")
    g = roadmap.geometry
    free = roadmap.free if area is None else roadmap.free & np.asarray(area, bool)
    if not free.any():
        raise ValueError("the area to cover has no free place")
    free_rows = np.nonzero(free.any(axis=1))[0]
    first_y, last_y = (g.origin_y_m + (free_rows[[0, -1]] + 0.5) * g.resolution_m).tolist()
    ys = list(np.arange(first_y, last_y + 1e-9, lane_spacing_m))
    if last_y - ys[-1] > 0.5 * g.resolution_m:
        ys.append(last_y)
    lanes: list[np.ndarray] = []
    for k, y in enumerate(ys):
        row = int(np.clip(np.floor((y - g.origin_y_m) / g.resolution_m), 0, g.height - 1))
        edges = np.diff(np.concatenate([[0], free[row].astype(np.int8), [0]]))
        starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
        runs = [np.array([[g.origin_x_m + (a + 0.5) * g.resolution_m, y],
                          [g.origin_x_m + (b + 0.5) * g.resolution_m, y]]) for a, b in zip(starts, ends)]
        if k % 2:
            runs = [run[::-1] for run in runs[::-1]]
        lanes.extend(runs)
    return lanes


def coverage_path(roadmap: FloorRoadmap, start_xy, lanes: list[np.ndarray],
                  snap_m: float = 0.0) -> tuple[np.ndarray, int]:
    """A full-coverage route from start_xy through every lane and back: from where it is, the robot drives the
    shortest path to the nearer end of the nearest lane not yet driven, then along it (greedy order). Returns the
    route's corner points, (n, 2), and the number of lanes it could not reach from the start."""
    if not lanes:
        raise ValueError("no lanes to drive")
    here = roadmap.node_at(*start_xy, snap_m=snap_m)
    start = here
    ends = np.array([[roadmap.node_at(*lane[0]), roadmap.node_at(*lane[1])] for lane in lanes])
    left = list(range(len(lanes)))
    route = [roadmap.node_xy([here])[0]]
    while left:
        paths = roadmap.shortest_paths([here])
        reach = paths.lengths_m[0][ends[left]]           # (lanes left, 2 ends)
        if not np.isfinite(reach).any():
            break   # the lanes left lie where the robot cannot go from here (walled-off free space)
        k, end = np.unravel_index(np.argmin(reach), reach.shape)
        lane = left.pop(int(k))
        route.extend(roadmap.node_xy(roadmap.path_nodes(paths, 0, int(ends[lane, end]))))
        other = int(ends[lane, 1 - end])
        route.append(roadmap.node_xy([other])[0])
        here = other
    back = roadmap.shortest_paths([here])
    route.extend(roadmap.node_xy(roadmap.path_nodes(back, 0, start)))
    return simplify_polyline(_without_repeats(np.array(route))), len(left)


def _without_repeats(points: np.ndarray) -> np.ndarray:
    keep = np.concatenate([[True], np.any(np.abs(np.diff(points, axis=0)) > 1e-9, axis=1)])
    return points[keep]
