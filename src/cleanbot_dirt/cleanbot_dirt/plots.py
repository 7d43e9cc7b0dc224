"""Dirt maps as PNG files: the learned expected dirt as a heat map on the floor, with a cleaning run drawn on it
(thesis Fig. 6.2 / 6.3). Built on matplotlib's Agg canvas directly, written atomically."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cleanbot_models.grid import GridGeometry
from cleanbot_tools.files import save_figure_png


def _extent(grid: GridGeometry) -> tuple[float, float, float, float]:
    return (grid.origin_x_m, grid.origin_x_m + grid.width * grid.resolution_m,
            grid.origin_y_m, grid.origin_y_m + grid.height * grid.resolution_m)


def draw_dirt_map(axes, grid: GridGeometry, expected: np.ndarray, occupancy: np.ndarray | None = None,
                  occupancy_grid: GridGeometry | None = None, route_xy: np.ndarray | None = None, cells=(),
                  title: str = "", vmax: float | None = None):
    """One panel: expected dirt (cells never observed blank), obstacles grey, the route and its cells on top."""
    shown = np.ma.masked_invalid(np.asarray(expected, float))
    image = axes.imshow(shown, origin="lower", extent=_extent(grid), cmap="magma_r", vmin=0.0, vmax=vmax,
                        interpolation="nearest")
    if occupancy is not None and occupancy_grid is not None:
        walls = np.ma.masked_where(np.asarray(occupancy) < 65, np.ones(occupancy.shape))
        axes.imshow(walls, origin="lower", extent=_extent(occupancy_grid), cmap="Greys", vmin=0.0, vmax=1.5,
                    interpolation="nearest")
    if route_xy is not None and len(route_xy):
        axes.plot(route_xy[:, 0], route_xy[:, 1], color="tab:blue", linewidth=0.9)
        axes.plot(*route_xy[0], marker="s", color="tab:green", markersize=6)
    if len(cells):
        rows, cols = np.asarray(cells).T
        axes.scatter(grid.origin_x_m + (cols + 0.5) * grid.resolution_m,
                     grid.origin_y_m + (rows + 0.5) * grid.resolution_m, s=3, color="tab:cyan", marker="s")
    axes.set_aspect("equal")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    if title:
        axes.set_title(title, fontsize="small")
    return image


def plot_dirt_map(path: str | Path, grid: GridGeometry, expected: np.ndarray, title: str = "", **panel) -> Path:
    """One dirt map with its colour bar (panel: draw_dirt_map's optional arguments)."""
    figure = Figure(figsize=(7.0, 5.2))
    axes = figure.subplots()
    image = draw_dirt_map(axes, grid, expected, title=title, **panel)
    figure.colorbar(image, ax=axes, label="expected dirt (particles)")
    figure.tight_layout()
    return save_figure_png(figure, path)


def draw_transition_matrix(axes, estimate: np.ndarray, class_labels=None, title: str = ""):
    """One panel of thesis Fig. 5.5: P-hat(s' = column | s = row) of one wipe (Eq. 5.8), each entry printed."""
    estimate = np.asarray(estimate, float)
    k = len(estimate)
    labels = list(class_labels) if class_labels is not None else [str(j) for j in range(k)]
    image = axes.imshow(estimate, cmap="Blues", vmin=0.0, vmax=1.0)
    for row in range(k):
        for column in range(k):
            value = estimate[row, column]
            axes.text(column, row, f"{value:.2f}", ha="center", va="center",
                      color="white" if value > 0.6 else "black")
    axes.set_xticks(range(k), labels)
    axes.set_yticks(range(k), labels)
    axes.set_xlabel("class after the wipe")
    axes.set_ylabel("class before")
    axes.set_title(title)
    return image
