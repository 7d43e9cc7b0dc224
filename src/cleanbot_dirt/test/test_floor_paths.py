"""The floor roadmap: inflation by the robot radius, shortest collision-free paths, full-coverage lanes."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cleanbot_dirt.floor_paths import (
    FloorRoadmap,
    UnreachableError,
    coarsened_occupancy,
    coverage_lanes,
    coverage_path,
    simplify_polyline,
)
from cleanbot_models.grid import GridGeometry

RES = 0.05


def _room(width_m=3.0, height_m=2.0, door=None):
    """A walled room (one cell thick walls); door = (y_min, y_max) of a doorway in a wall at x = width / 2."""
    geometry = GridGeometry.covering(0.0, 0.0, width_m, height_m, RES)
    cells = np.zeros(geometry.shape, np.int8)
    cells[[0, -1], :] = 100
    cells[:, [0, -1]] = 100
    if door is not None:
        col = geometry.width // 2
        cells[:, col] = 100
        rows = np.arange(geometry.height)
        ys = (rows + 0.5) * RES
        cells[(ys > door[0]) & (ys < door[1]), col] = 0
    return cells, geometry


def _segments_free(roadmap: FloorRoadmap, route: np.ndarray) -> bool:
    for a, b in zip(route[:-1], route[1:]):
        for t in np.linspace(0.0, 1.0, int(np.ceil(np.linalg.norm(b - a) / (RES / 4))) + 1):
            row, col = roadmap.geometry.cell_of(*(a + t * (b - a)))
            if not roadmap.free[row, col]:
                return False
    return True


def test_inflation_keeps_the_robot_centre_a_radius_from_every_wall():
    cells, geometry = _room()
    roadmap = FloorRoadmap(cells, geometry, robot_radius_m=0.17)
    xs, ys = geometry.cell_centres()
    # the walls' inner faces are at x = 0.05 and y = 0.05 (one cell thick)
    gap = np.minimum.reduce([xs - RES, 3.0 - RES - xs, ys - RES, 2.0 - RES - ys])
    assert not roadmap.free[gap <= 0.17].any()
    assert roadmap.free[gap > 0.17 + RES].all()
    careful = FloorRoadmap(cells, geometry, robot_radius_m=0.17, margin_m=0.05)
    assert not careful.free[gap <= 0.22].any() and careful.free[gap > 0.22 + RES].all()
    with pytest.raises(ValueError, match="safety margin"):
        FloorRoadmap(cells, geometry, robot_radius_m=0.17, margin_m=-0.1)


def test_shortest_paths_on_an_open_floor_are_octile_distances():
    cells, geometry = _room()
    roadmap = FloorRoadmap(cells, geometry, robot_radius_m=0.0)
    a, b = roadmap.node_at(0.525, 0.525), roadmap.node_at(2.425, 1.225)
    paths = roadmap.shortest_paths([a])
    d_col, d_row = 38, 14
    assert paths.lengths_m[0, b] == pytest.approx(RES * (d_col - d_row + d_row * math.sqrt(2)))
    nodes = roadmap.path_nodes(paths, 0, b)
    assert nodes[0] == a and nodes[-1] == b
    steps = np.diff(roadmap.node_xy(nodes), axis=0)
    assert np.linalg.norm(steps, axis=1).sum() == pytest.approx(paths.lengths_m[0, b])


def test_paths_go_through_a_doorway_and_not_through_one_too_narrow():
    cells, geometry = _room(door=(1.2, 1.8))
    roadmap = FloorRoadmap(cells, geometry, robot_radius_m=0.17)
    a, b = roadmap.node_at(0.5, 0.5), roadmap.node_at(2.5, 0.5)
    paths = roadmap.shortest_paths([a])
    route = roadmap.node_xy(roadmap.path_nodes(paths, 0, b))
    assert route[:, 1].max() > 1.2 and _segments_free(roadmap, route)
    # up to the doorway's free middle (the robot keeps 0.17 m + half a cell from its jambs at y 1.2 and 1.8) and down
    assert 2 * math.hypot(1.0, 1.42 - 0.5) - RES < paths.lengths_m[0, b] < 2 * math.hypot(1.0, 1.58 - 0.5) + RES

    narrow = FloorRoadmap(*_room(door=(1.2, 1.5)), robot_radius_m=0.17)   # 0.3 m: narrower than the robot
    a, b = narrow.node_at(0.5, 0.5), narrow.node_at(2.5, 0.5)
    with pytest.raises(UnreachableError, match="cannot be reached"):
        narrow.path_nodes(narrow.shortest_paths([a]), 0, b)


def test_diagonal_moves_never_cut_an_obstacle_corner():
    cells = np.zeros((3, 3), np.int8)
    cells[0, 1] = 100
    roadmap = FloorRoadmap(cells, GridGeometry(1.0, 3, 3), robot_radius_m=0.0)
    a, b = roadmap.node_at(0.5, 0.5), roadmap.node_at(2.5, 0.5)
    paths = roadmap.shortest_paths([a])
    # both diagonals past the block would cut its corners: up, across two cells, down (4), not 2 sqrt(2)
    assert paths.lengths_m[0, b] == pytest.approx(4.0)


def test_places_snap_to_the_nearest_free_cell_within_reach():
    cells, geometry = _room()
    roadmap = FloorRoadmap(cells, geometry, robot_radius_m=0.17)
    with pytest.raises(UnreachableError, match="from the nearest place"):
        roadmap.node_at(0.1, 1.0)
    node = roadmap.node_at(0.1, 1.0, snap_m=0.2)
    assert roadmap.node_xy([node])[0][0] > 0.17
    with pytest.raises(UnreachableError, match="outside the map"):
        roadmap.node_at(5.0, 1.0, snap_m=10.0)
    with pytest.raises(UnreachableError, match="not a finite"):
        roadmap.node_at(float("nan"), 1.0)


def test_maps_without_room_for_the_robot_are_refused():
    with pytest.raises(ValueError, match="no free cell"):
        FloorRoadmap(np.full((10, 10), -1, np.int8), GridGeometry(RES, 10, 10), 0.17)
    with pytest.raises(ValueError, match="no cell of the map is free"):
        FloorRoadmap(*_room(0.4, 0.4), robot_radius_m=0.17)
    with pytest.raises(ValueError, match="occupancy array"):
        FloorRoadmap(np.zeros((3, 4), np.int8), GridGeometry(RES, 3, 3), 0.17)
    assert FloorRoadmap(np.full((10, 10), -1, np.int8), GridGeometry(RES, 10, 10), 0.0,
                        unknown_is_free=True).free.all()


def test_coarsening_keeps_every_obstacle_and_unknown_part():
    cells = np.zeros((4, 5), np.int8)
    cells[0, 0] = 100
    cells[3, 2] = -1
    coarse, geometry = coarsened_occupancy(cells, GridGeometry(0.05, 5, 4, 1.0, 2.0), 2)
    assert geometry == GridGeometry(0.10, 3, 2, 1.0, 2.0)
    assert coarse.tolist() == [[100, 0, -1], [0, -1, -1]]   # the padding beyond the last column is unknown


def test_full_coverage_passes_near_every_free_cell_and_returns_to_the_start():
    cells, geometry = _room(4.0, 3.0, door=(1.0, 2.0))
    roadmap = FloorRoadmap(cells, geometry, robot_radius_m=0.17)
    spacing = 0.30 - 0.025
    route, skipped = coverage_path(roadmap, (0.5, 0.5), coverage_lanes(roadmap, spacing))
    assert skipped == 0 and np.allclose(route[0], route[-1], atol=RES) and _segments_free(roadmap, route)
    dense = np.vstack([np.linspace(a, b, max(2, int(np.linalg.norm(b - a) / 0.01)))
                       for a, b in zip(route[:-1], route[1:])])
    free_xy = roadmap.node_xy(np.arange(roadmap.node_count))
    gaps = np.min(np.linalg.norm(free_xy[:, None, :] - dense[None, ::3, :], axis=2), axis=1)
    assert gaps.max() <= spacing / 2 + RES


def test_simplified_polylines_keep_only_the_corners():
    points = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [3, 3]], float)
    assert simplify_polyline(points).tolist() == [[0, 0], [2, 0], [2, 2], [3, 3]]


def test_coverage_of_an_area_stays_in_it_and_walled_off_lanes_are_counted():
    cells, geometry = _room(4.0, 3.0, door=(1.0, 2.0))
    roadmap = FloorRoadmap(cells, geometry, robot_radius_m=0.17)
    xs, _ = geometry.cell_centres()
    lanes = coverage_lanes(roadmap, 0.275, area=xs > 2.0)
    assert all(lane[:, 0].min() > 2.0 for lane in lanes)
    _, skipped = coverage_path(roadmap, (0.5, 0.5), lanes)
    assert skipped == 0
    closed = FloorRoadmap(*_room(4.0, 3.0, door=(0.0, 0.0)), robot_radius_m=0.17)   # no doorway
    _, skipped = coverage_path(closed, (0.5, 0.5), coverage_lanes(closed, 0.275))
    assert skipped == len([lane for lane in coverage_lanes(closed, 0.275) if lane[:, 0].min() > 2.0]) > 0
    with pytest.raises(ValueError, match="no free place"):
        coverage_lanes(roadmap, 0.275, area=np.zeros(geometry.shape, bool))
