"""The table's state from one RGB-D view (thesis Sec. 5.1.2-5.1.3).

1. find_table: the dominant plane whose normal is near the floor normal (z of the robot's base frame, REP-103),
   among the points above min_height_m (the floor is such a plane too), by the one RANSAC plane fit
   (cleanbot_models.planes, shared with the coverage package).
2. table_grid: the inliers' convex hull, and a regular grid of tool-sized cells (4 cm in the thesis) laid along the
   hull's minimum-area rectangle, so that rows follow the table's edges; a cell belongs to the table when all of it
   lies inside the hull.
3. ColourClasses: K colour classes in Lab by EM on a Gaussian mixture (the thesis used OpenCV's EM; scikit-learn's
   GaussianMixture here) or by k-means; fitted once, on the first view, so a class keeps its number in every later
   view.
4. observe_table: every table point's class and cell, each cell's pixel counts per class and its class
   distribution P(s_i = j).
5. paired_labels: the classes of the same table points before and after a wipe of some cells, paired by their
   position in the table plane (nearest neighbour within pair_distance_m), the input of the counting matrix.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from cleanbot_models.planes import fit_plane_ransac

THESIS_CELL_SIZE_M = 0.04
UP = np.array([0.0, 0.0, 1.0])


class TableNotFound(ValueError):
    """No plane in view qualifies as the table; the message says why."""


@dataclass(frozen=True)
class TableParameters:
    """cell_size_m: the side of a cell (one tool footprint); inlier_distance_m: the plane's band; max_tilt_deg:
    how far the table's normal may lean from the floor normal; min_height_m: points lower than this (base frame)
    are floor; min_table_points: fewer inliers are no table; planes_tried: horizontal candidates are looked for
    among this many planes, the largest first; fit_points / ransac_iterations: the RANSAC sample and hypotheses."""
    cell_size_m: float = THESIS_CELL_SIZE_M
    inlier_distance_m: float = 0.01
    max_tilt_deg: float = 10.0
    min_height_m: float = 0.2
    min_table_points: int = 500
    planes_tried: int = 4
    fit_points: int = 4000
    ransac_iterations: int = 200

    def __post_init__(self):
        if not (self.cell_size_m > 0 and self.inlier_distance_m > 0 and 0 <= self.max_tilt_deg < 90
                and self.min_table_points >= 3 and self.planes_tried >= 1 and self.fit_points >= 3
                and self.ransac_iterations >= 1):
            raise ValueError(f"table parameters out of range: {self}")


@dataclass(frozen=True)
class TablePlane:
    centroid: np.ndarray
    normal: np.ndarray        # unit, pointing up
    inliers: np.ndarray       # (N,) bool over the points given to find_table


def find_table(points: np.ndarray, parameters: TableParameters, rng: np.random.Generator) -> TablePlane:
    """Step 1 of the module docstring; TableNotFound with the reason when nothing qualifies."""
    points = np.asarray(points, float).reshape(-1, 3)
    valid = np.all(np.isfinite(points), axis=1) & (points[:, 2] >= parameters.min_height_m)
    candidates = np.flatnonzero(valid)
    cos_tilt = np.cos(np.radians(parameters.max_tilt_deg))
    seen = []
    for _ in range(parameters.planes_tried):
        if len(candidates) < parameters.min_table_points:
            break
        sample = candidates if len(candidates) <= parameters.fit_points else \
            rng.choice(candidates, parameters.fit_points, replace=False)
        fit = fit_plane_ransac(points[sample], parameters.inlier_distance_m, parameters.ransac_iterations, rng)
        if fit is None:
            break
        centroid, normal, _ = fit
        normal = normal if normal @ UP >= 0 else -normal
        on_plane = candidates[np.abs((points[candidates] - centroid) @ normal) < parameters.inlier_distance_m]
        if len(on_plane) < parameters.min_table_points:
            break
        if normal @ UP >= cos_tilt:
            inliers = np.zeros(len(points), bool)
            inliers[on_plane] = True
            return TablePlane(points[on_plane].mean(axis=0), normal, inliers)
        seen.append(f"{len(on_plane)} points tilted {np.degrees(np.arccos(min(1.0, normal @ UP))):.0f} deg")
        candidates = np.setdiff1d(candidates, on_plane)
    above = int(valid.sum())
    raise TableNotFound(f"no table in view: no plane of at least {parameters.min_table_points} points within "
                        f"{parameters.max_tilt_deg:g} deg of horizontal among the {above} points above "
                        f"{parameters.min_height_m:g} m" + (f" (planes seen: {'; '.join(seen)})" if seen else ""))


@dataclass(frozen=True)
class TableGrid:
    """Cells of cell_size_m on the table plane: cell (r, c) spans [origin + c s u, + (c + 1) s u] x [origin + r s v,
    + (r + 1) s v]. on_table (rows, columns) marks the cells inside the hull; the table's cells are numbered
    row by row among those."""
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    normal: np.ndarray
    cell_size_m: float
    on_table: np.ndarray
    hull_uv: np.ndarray

    @property
    def cell_count(self) -> int:
        return int(self.on_table.sum())

    @property
    def cell_rows_columns(self) -> np.ndarray:
        """(M, 2) the row and column of each table cell."""
        return np.argwhere(self.on_table)

    def cell_centres(self) -> np.ndarray:
        """(M, 3) the centres of the table cells, on the plane."""
        rc = self.cell_rows_columns + 0.5
        return self.origin + self.cell_size_m * (rc[:, 1:2] * self.u + rc[:, 0:1] * self.v)

    def plane_coordinates(self, points: np.ndarray) -> np.ndarray:
        """(N, 2) points in the grid's (u, v) frame, metres from its origin."""
        d = np.asarray(points, float) - self.origin
        return np.c_[d @ self.u, d @ self.v]

    def cell_of(self, points: np.ndarray) -> np.ndarray:
        """(N,) the table cell each point lies over, -1 off the table's cells."""
        uv = self.plane_coordinates(points) / self.cell_size_m
        column, row = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
        rows, columns = self.on_table.shape
        inside = (row >= 0) & (row < rows) & (column >= 0) & (column < columns)
        numbering = np.full(self.on_table.shape, -1)
        numbering[self.on_table] = np.arange(self.cell_count)
        cells = np.full(len(uv), -1)
        cells[inside] = numbering[row[inside], column[inside]]
        return cells


def table_grid(points: np.ndarray, plane: TablePlane, cell_size_m: float = THESIS_CELL_SIZE_M) -> TableGrid:
    """Step 2 of the module docstring on the plane's inliers; TableNotFound when no whole cell fits the hull."""
    on_plane = np.asarray(points, float)[plane.inliers]
    normal = plane.normal
    u0 = np.cross([0.0, 1.0, 0.0], normal)            # along base x, in the plane
    u0 /= np.linalg.norm(u0)
    v0 = np.cross(normal, u0)
    flat = (on_plane - plane.centroid) @ np.c_[u0, v0]
    try:
        hull = flat[ConvexHull(flat).vertices]
    except QhullError as exc:
        raise TableNotFound(f"the table's points span no area ({exc.__class__.__name__})") from None
    # The minimum-area rectangle has a side along a hull edge: try each edge's direction.
    edges = np.roll(hull, -1, axis=0) - hull
    best = None
    for angle in np.arctan2(edges[:, 1], edges[:, 0]):
        rotation = np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])
        turned = hull @ rotation.T
        area = np.ptp(turned[:, 0]) * np.ptp(turned[:, 1])
        if best is None or area < best[0]:
            best = (area, rotation, turned)
    _, rotation, turned = best
    u = rotation[0, 0] * u0 + rotation[0, 1] * v0
    v = rotation[1, 0] * u0 + rotation[1, 1] * v0
    low, high = turned.min(axis=0), turned.max(axis=0)
    columns, rows = np.maximum(1, np.floor((high - low) / cell_size_m).astype(int))
    # The grid is centred on the rectangle; a cell is on the table when its four corners are inside the hull.
    low = low + 0.5 * ((high - low) - cell_size_m * np.array([columns, rows]))
    equations = ConvexHull(turned).equations
    corners_u = low[0] + cell_size_m * np.arange(columns + 1)
    corners_v = low[1] + cell_size_m * np.arange(rows + 1)
    cu, cv = np.meshgrid(corners_u, corners_v)
    inside = np.all(np.c_[cu.ravel(), cv.ravel()] @ equations[:, :2].T + equations[:, 2] <= 1e-9, axis=1)
    inside = inside.reshape(rows + 1, columns + 1)
    on_table = inside[:-1, :-1] & inside[1:, :-1] & inside[:-1, 1:] & inside[1:, 1:]
    if not on_table.any():
        raise TableNotFound(f"no whole {cell_size_m * 100:g} cm cell fits on the table seen "
                            f"({np.ptp(turned[:, 0]):.2f} x {np.ptp(turned[:, 1]):.2f} m)")
    origin = plane.centroid + low[0] * u + low[1] * v
    return TableGrid(origin, u, v, normal, float(cell_size_m), on_table, turned - low)


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """(N, 3) RGB in 0..1 as CIE Lab (L in 0..100), the colour space Sec. 5.1.3 found best."""
    rgb = np.clip(np.asarray(rgb, np.float32).reshape(-1, 1, 3), 0.0, 1.0)
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab).reshape(-1, 3).astype(float)


@dataclass(frozen=True)
class ColourClasses:
    """K colour classes in Lab: a fitted scikit-learn model (GaussianMixture or KMeans) and each class's mean."""
    model: object
    mean_lab: np.ndarray
    method: str

    @property
    def count(self) -> int:
        return len(self.mean_lab)

    def classify(self, lab: np.ndarray) -> np.ndarray:
        return np.asarray(self.model.predict(np.asarray(lab, float)), int)


def fit_colour_classes(lab: np.ndarray, k: int, rng: np.random.Generator, method: str = "em",
                       max_samples: int = 20000, min_class_fraction: float = 0.002) -> ColourClasses:
    """Step 3 of the module docstring; ValueError when the table's colours do not hold k classes (fewer distinct
    colours, or a class of under min_class_fraction of the pixels)."""
    from sklearn.cluster import KMeans
    from sklearn.mixture import GaussianMixture

    lab = np.asarray(lab, float).reshape(-1, 3)
    if k < 1:
        raise ValueError(f"the number of colour classes must be at least 1, got {k}")
    if method not in ("em", "kmeans"):
        raise ValueError(f"unknown colour clustering method '{method}' (em or kmeans)")
    distinct = len(np.unique(np.round(lab, 1), axis=0))
    if distinct < k:
        raise ValueError(f"K = {k} colour classes asked, but the table shows only {distinct} distinct colours")
    sample = lab if len(lab) <= max_samples else lab[rng.choice(len(lab), max_samples, replace=False)]
    seed = int(rng.integers(2**31 - 1))
    model = (GaussianMixture(k, covariance_type="full", random_state=seed, reg_covar=1e-3) if method == "em"
             else KMeans(k, n_init=4, random_state=seed))
    model.fit(sample)
    labels = np.asarray(model.predict(sample), int)
    shares = np.bincount(labels, minlength=k) / len(labels)
    if shares.min() < min_class_fraction:
        raise ValueError(f"K = {k} colour classes asked, but the table's colours hold fewer: class shares "
                         f"{', '.join(f'{s:.3f}' for s in shares)} (one under {min_class_fraction:g})")
    means = np.array([sample[labels == j].mean(axis=0) for j in range(k)])
    # Classes numbered by lightness, darkest first: the numbering then means the same on the next table.
    order = np.argsort(means[:, 0])
    return ColourClasses(_Relabelled(model, order), means[order], method)


class _Relabelled:
    """A fitted model whose class numbers are renumbered: new label i is old label order[i]."""

    def __init__(self, model, order: np.ndarray):
        self.model, self.old_to_new = model, np.argsort(order)

    def predict(self, x):
        return self.old_to_new[self.model.predict(x)]


@dataclass(frozen=True)
class TableObservation:
    """One view of the table: per table point its class (labels), cell (-1 off the cells) and plane coordinates;
    pixel_counts (M, K) per cell and class, and distributions (M, K), P(s_i = j) (uniform for a cell no point
    fell on)."""
    labels: np.ndarray
    cells: np.ndarray
    plane_uv: np.ndarray
    pixel_counts: np.ndarray
    distributions: np.ndarray

    @property
    def dominant_classes(self) -> np.ndarray:
        return np.argmax(self.distributions, axis=1)


def observe_table(points: np.ndarray, rgb: np.ndarray, grid: TableGrid, classes: ColourClasses,
                  band_m: float = 0.01) -> TableObservation:
    """Step 4 of the module docstring for the points within band_m of the grid's plane; rgb (N, 3) in 0..1."""
    points, rgb = np.asarray(points, float).reshape(-1, 3), np.asarray(rgb).reshape(-1, 3)
    if len(points) != len(rgb):
        raise ValueError(f"{len(points)} points but {len(rgb)} colours")
    finite = np.all(np.isfinite(points), axis=1)
    near = finite.copy()
    near[finite] = np.abs((points[finite] - grid.origin) @ grid.normal) < band_m
    points, rgb = points[near], rgb[near]
    labels = classes.classify(rgb_to_lab(rgb)) if len(points) else np.zeros(0, int)
    cells = grid.cell_of(points)
    on = cells >= 0
    counts = np.zeros((grid.cell_count, classes.count))
    np.add.at(counts, (cells[on], labels[on]), 1.0)
    totals = counts.sum(axis=1, keepdims=True)
    distributions = np.where(totals > 0, counts / np.maximum(totals, 1.0), 1.0 / classes.count)
    return TableObservation(labels, cells, grid.plane_coordinates(points), counts, distributions)


def paired_labels(before: TableObservation, after: TableObservation, wiped_cells,
                  pair_distance_m: float = 0.003) -> tuple[np.ndarray, np.ndarray]:
    """Step 5 of the module docstring: (classes before, classes after) of the points of the wiped cells seen in
    both views."""
    wiped = np.asarray(list(wiped_cells), int)
    mine_before = np.isin(before.cells, wiped)
    mine_after = np.isin(after.cells, wiped)
    if not mine_before.any() or not mine_after.any():
        return np.zeros(0, int), np.zeros(0, int)
    tree = cKDTree(before.plane_uv[mine_before])
    distance, nearest = tree.query(after.plane_uv[mine_after], distance_upper_bound=pair_distance_m)
    paired = np.isfinite(distance)
    return before.labels[mine_before][nearest[paired]], after.labels[mine_after][paired]
