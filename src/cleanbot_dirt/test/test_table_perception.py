"""The table's state from one view (thesis Sec. 5.1.2-5.1.3) on a synthetic cloud with a known table: a white
0.46 x 0.70 m table top at 0.6 m, turned 20 deg, with two orange paint spots, above a floor and beside a wall."""
import numpy as np
import pytest

from cleanbot_dirt.table_perception import (
    TableNotFound,
    TableParameters,
    find_table,
    fit_colour_classes,
    observe_table,
    paired_labels,
    rgb_to_lab,
    table_grid,
)
from cleanbot_dirt.wiping_transitions import TransitionCounts

WHITE, ORANGE, FLOOR, WALL = (245, 245, 240), (235, 120, 25), (180, 170, 150), (200, 205, 210)
TURN = np.radians(20.0)
CENTRE = np.array([0.6, -0.2, 0.6])
SPOTS = [(-0.10, 0.15), (0.08, -0.20)]          # in the table's own frame, metres
SPOT_RADIUS_M = 0.05


def _table_frame(local_uv):
    c, s = np.cos(TURN), np.sin(TURN)
    return CENTRE + np.c_[c * local_uv[:, 0] - s * local_uv[:, 1], s * local_uv[:, 0] + c * local_uv[:, 1],
                          np.zeros(len(local_uv))]


def _scene(rng, with_table=True, paint=True, noise_m=0.002):
    step = 0.004
    u, v = np.meshgrid(np.arange(-0.23, 0.23, step), np.arange(-0.35, 0.35, step))
    local = np.c_[u.ravel(), v.ravel()]
    painted = np.zeros(len(local), bool)
    if paint:
        for spot in SPOTS:
            painted |= np.linalg.norm(local - spot, axis=1) < SPOT_RADIUS_M
    table = _table_frame(local)
    table_rgb = np.where(painted[:, None], ORANGE, WHITE)
    fx, fy = np.meshgrid(np.arange(0.0, 1.5, 0.01), np.arange(-1.0, 1.0, 0.01))
    floor = np.c_[fx.ravel(), fy.ravel(), np.zeros(fx.size)]
    wy, wz = np.meshgrid(np.arange(-1.0, 1.0, 0.01), np.arange(0.0, 2.0, 0.01))
    wall = np.c_[np.full(wy.size, 1.5), wy.ravel(), wz.ravel()]
    parts = [(floor, FLOOR), (wall, WALL)] + ([(table, table_rgb)] if with_table else [])
    points = np.vstack([p for p, _ in parts]) + rng.normal(0.0, noise_m, (sum(len(p) for p, _ in parts), 3))
    rgb = np.vstack([np.broadcast_to(np.asarray(c), (len(p), 3)) for p, c in parts]) / 255.0
    return points, rgb, painted


def test_the_table_is_found_gridded_along_its_edges_and_its_paint_classified():
    rng = np.random.default_rng(0)
    points, rgb, painted = _scene(rng)
    plane = find_table(points, TableParameters(), rng)                # the wall is larger, but upright
    assert plane.normal[2] > 0.999 and plane.centroid[2] == pytest.approx(0.6, abs=0.003)
    assert plane.inliers.sum() == pytest.approx(len(painted), rel=0.01)
    grid = table_grid(points, plane)
    # 11 x 17 whole 4 cm cells on 0.46 x 0.70 m, the rows along the turned table's edges.
    assert grid.on_table.shape in ((17, 11), (11, 17)) and grid.cell_count == 187
    assert abs(abs(np.arctan2(grid.u[1], grid.u[0])) % (np.pi / 2) - TURN) < np.radians(1.0)
    lab = rgb_to_lab(rgb[plane.inliers])
    classes = fit_colour_classes(lab, 2, rng)
    assert classes.mean_lab[0, 0] < classes.mean_lab[1, 0]             # paint (darker) is class 0
    seen = observe_table(points, rgb, grid, classes)
    assert np.all(seen.distributions.sum(axis=1) == pytest.approx(1.0))
    # The cells whose centre lies in a spot are mostly paint, those far from both are white.
    centres = seen.distributions.shape[0]
    local = _local_uv(grid.cell_centres())
    distance = np.min([np.linalg.norm(local - s, axis=1) for s in SPOTS], axis=0)
    assert np.all(seen.distributions[distance < 0.02, 0] > 0.6) and centres == 187
    assert np.all(seen.distributions[distance > 0.09, 0] == 0.0)
    assert 0.04 < seen.pixel_counts[:, 0].sum() / seen.pixel_counts.sum() < 0.15


def _local_uv(xyz):
    d = xyz[:, :2] - CENTRE[:2]
    c, s = np.cos(TURN), np.sin(TURN)
    return np.c_[c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]]


def test_a_wipe_is_learned_from_the_same_table_points_before_and_after():
    rng = np.random.default_rng(1)
    points, rgb, painted = _scene(rng)
    plane = find_table(points, TableParameters(), rng)
    grid = table_grid(points, plane)
    classes = fit_colour_classes(rgb_to_lab(rgb[plane.inliers]), 2, rng)
    before = observe_table(points, rgb, grid, classes)
    wiped = int(np.argmax(before.pixel_counts[:, 0]))
    # The wipe takes the paint off that cell; everything else stays as it was.
    after_rgb = rgb.copy()
    in_cell = grid.cell_of(points) == wiped
    after_rgb[in_cell & np.all(np.isclose(rgb, np.divide(ORANGE, 255.0)), axis=1)] = np.divide(WHITE, 255.0)
    after = observe_table(points, after_rgb, grid, classes)
    was, now = paired_labels(before, after, [wiped])
    assert len(was) == before.pixel_counts[wiped].sum() and np.all(now == 1)
    learned = TransitionCounts.uniform(2).observed(was, now)
    # The cell held paint only: paint's row is learned, white's not yet (no white pixel was wiped).
    assert learned.estimate()[0, 1] > 0.99 and list(learned.unconverged_classes()) == [1]


def test_no_table_in_view_and_too_many_colour_classes_are_refused_with_the_reason():
    rng = np.random.default_rng(2)
    points, rgb, _ = _scene(rng, with_table=False)
    with pytest.raises(TableNotFound, match=r"no table in view.*planes seen: .* tilted 90 deg"):
        find_table(points, TableParameters(), rng)
    with pytest.raises(TableNotFound, match="no table in view"):
        find_table(np.full((100, 3), np.nan), TableParameters(), rng)
    table_points, table_rgb, _ = _scene(rng, paint=False)
    plane = find_table(table_points, TableParameters(), rng)
    with pytest.raises(ValueError, match="K = 2 colour classes asked, but the table shows only 1 distinct"):
        fit_colour_classes(rgb_to_lab(table_rgb[plane.inliers]), 2, rng)
    with pytest.raises(ValueError, match="unknown colour clustering method"):
        fit_colour_classes(rgb_to_lab(table_rgb[plane.inliers]), 1, rng, method="dbscan")


def test_k_means_finds_the_same_paint_as_em():
    rng = np.random.default_rng(3)
    points, rgb, _ = _scene(rng)
    plane = find_table(points, TableParameters(), rng)
    grid = table_grid(points, plane)
    lab = rgb_to_lab(rgb[plane.inliers])
    em = observe_table(points, rgb, grid, fit_colour_classes(lab, 2, rng, method="em"))
    kmeans = observe_table(points, rgb, grid, fit_colour_classes(lab, 2, rng, method="kmeans"))
    assert np.array_equal(em.dominant_classes, kmeans.dominant_classes)
