"""The table's state as the simulated PR2's head camera sees the two ch. 5 set-ups (the `table` and `table_cloth`
scenarios), checked against the simulator's own paint (ground truth, for evaluation only)."""
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from cleanbot_dirt.table_perception import (
    TableParameters,
    find_table,
    fit_colour_classes,
    observe_table,
    rgb_to_lab,
    table_grid,
)
from cleanbot_models.pinhole import PinholeIntrinsics, frame_points
from cleanbot_models.scenario import load_scenario
from cleanbot_sim.manipulation import ManipulationSimulation
from cleanbot_sim.table_surface import PAINT

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.mark.parametrize("scenario_name, classes_k, min_agreement", [("table", 2, 0.95), ("table_cloth", 3, 0.9)])
def test_the_head_camera_finds_the_whole_table_and_the_paint_on_it(scenario_name, classes_k, min_agreement):
    scenario = load_scenario(scenario_name, [CONFIG])
    sim = ManipulationSimulation(scenario)
    try:
        rgb, depth = sim.render()
        camera, pose = sim.config.camera, sim.pr2.head_camera_pose()
        truth_xy = np.c_[[a.ravel() for a in sim.table.cell_centres()]].T
        truth_paint = sim.table.classes.ravel() == PAINT
    finally:
        sim.close()
    optical, colours = frame_points(depth, rgb, PinholeIntrinsics(camera.fx, camera.fy, camera.cx, camera.cy),
                                    stride=1)
    points = optical @ pose[:3, :3].T + pose[:3, 3]          # the base frame: the PR2 stands at the origin
    rng = np.random.default_rng(0)
    plane = find_table(points, TableParameters(), rng)
    assert plane.normal[2] > 0.999 and plane.centroid[2] == pytest.approx(scenario.table.height_m, abs=0.005)
    grid = table_grid(points, plane)
    # The 0.45 x 0.49 m table holds 11 x 12 whole 4 cm cells, the thesis's 132: all of it is in view.
    assert grid.cell_count == 132
    classes = fit_colour_classes(rgb_to_lab(colours[plane.inliers]), classes_k, rng)
    seen = observe_table(points, colours, grid, classes)
    assert seen.pixel_counts.sum(axis=1).min() > 50            # every cell is seen by many pixels
    # The class nearest the paint's colour is the paint; per cell, its share against the simulator's.
    paint = int(np.argmin(np.linalg.norm(classes.mean_lab - rgb_to_lab(np.array([scenario.table.paint_color]) / 255.0),
                                         axis=1)))
    tree = cKDTree(truth_xy)
    truth_share = np.array([truth_paint[tree.query_ball_point(c[:2], grid.cell_size_m / 2, p=np.inf)].mean()
                            for c in grid.cell_centres()])
    agreement = np.mean((seen.dominant_classes == paint) == (truth_share > 0.5))
    assert agreement >= min_agreement, f"{agreement:.3f} of the cells agree with the simulator's paint"
    assert np.abs(seen.distributions[:, paint] - truth_share).mean() < 0.06
