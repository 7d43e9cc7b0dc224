"""The table of thesis ch. 5: a cloth of one or two colours with removable paint, as a grid of colour classes.

Class 0 is the paint (the dirt), classes 1.. the cloth colours. Wiping a cell changes paint to the cloth
beneath with the probability of its class (p_change; cloth classes normally never change), which the head
camera sees in its next image because the table-top texture is drawn from the grid. With the setup's
smear_probability, the sponge carries paint it removes onto a neighbouring cell (the noise of Fig. 5.5b).
"""
from __future__ import annotations

import numpy as np

from cleanbot_models.scenario import TableSetup

PAINT = 0


class TableSurface:
    def __init__(self, setup: TableSetup, rng: np.random.Generator | None = None):
        self.setup = setup
        self.rows = max(1, int(round(setup.size_xy[1] / setup.cell_size_m)))
        self.cols = max(1, int(round(setup.size_xy[0] / setup.cell_size_m)))
        self.rng = rng if rng is not None else np.random.default_rng(setup.seed)
        cols = np.arange(self.cols)[None, :].repeat(self.rows, axis=0)
        two = len(setup.cloth_colors) > 1
        self.cloth = np.where(two & (cols >= self.cols // 2), 2, 1).astype(np.int8)
        self.classes = self.cloth.copy()
        self.p_change = np.zeros(1 + len(setup.cloth_colors))
        self.p_change[PAINT] = setup.p_remove_paint
        spots = np.random.default_rng(setup.seed)
        xs, ys = self.cell_centres()
        for _ in range(setup.paint_spots):
            cx = spots.uniform(xs.min(), xs.max())
            cy = spots.uniform(ys.min(), ys.max())
            radius = setup.spot_radius_m * spots.uniform(0.5, 1.0)
            self.classes[(xs - cx) ** 2 + (ys - cy) ** 2 <= radius**2] = PAINT
        self.version = 0   # grows whenever a cell changes (the texture must be redrawn)

    @property
    def colors(self) -> np.ndarray:
        return np.array([self.setup.paint_color, *self.setup.cloth_colors], dtype=np.uint8)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """World x, y of every cell centre, shape (rows, cols); row 0 at the table's low-y edge."""
        s = self.setup
        x0 = s.center_xy[0] - s.size_xy[0] / 2
        y0 = s.center_xy[1] - s.size_xy[1] / 2
        xs = x0 + (np.arange(self.cols) + 0.5) * (s.size_xy[0] / self.cols)
        ys = y0 + (np.arange(self.rows) + 0.5) * (s.size_xy[1] / self.rows)
        return np.meshgrid(xs, ys)

    def cells_under(self, face_pose: np.ndarray, face_size: tuple[float, float], contact_tolerance_m: float = 0.01):
        """Mask of the cells whose centres lie under a face (4x4 pose, z = the face normal pointing into the table)
        that touches the table top, lies flat on it (within about 25 deg) and is within the tolerance of it."""
        normal = face_pose[:3, 2]
        if normal[2] > -0.9 or abs(face_pose[2, 3] - self.setup.top_z) > contact_tolerance_m:
            return np.zeros((self.rows, self.cols), dtype=bool)
        xs, ys = self.cell_centres()
        rel = np.stack([xs - face_pose[0, 3], ys - face_pose[1, 3]], axis=-1)
        along_x = rel @ face_pose[:2, 0] / max(np.linalg.norm(face_pose[:2, 0]), 1e-9)
        along_y = rel @ face_pose[:2, 1] / max(np.linalg.norm(face_pose[:2, 1]), 1e-9)
        return (np.abs(along_x) <= face_size[0] / 2) & (np.abs(along_y) <= face_size[1] / 2)

    def wipe(self, mask: np.ndarray) -> int:
        """One wipe over the masked cells: each changes to its cloth with its class's probability, and each cell
        whose paint it removes smears, with the setup's smear_probability, onto one 4-neighbour inside the table
        that is not paint (chosen uniformly; none when all are paint), which becomes paint.

        Returns the cells whose class changed: removals plus smears, less any cell that ends the wipe as it began
        (paint removed, then smeared back on from a neighbour)."""
        before = self.classes.copy()
        chance = self.p_change[self.classes]
        changed = mask & (self.rng.random(mask.shape) < chance)
        self.classes[changed] = self.cloth[changed]
        if self.setup.smear_probability > 0.0:   # draws nothing otherwise: a seed's wipes stay as they were
            self._smear(np.argwhere(changed & (before == PAINT)))
        changed_cells = int((self.classes != before).sum())
        if changed_cells:
            self.version += 1
        return changed_cells

    def _smear(self, removed: np.ndarray) -> None:
        """Each removed cell in turn (row-major), so a cell smeared onto is paint for the cells after it."""
        for r, c in removed:
            if self.rng.random() >= self.setup.smear_probability:
                continue
            targets = [(r + dr, c + dc) for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
                       if 0 <= r + dr < self.rows and 0 <= c + dc < self.cols and self.classes[r + dr, c + dc] != PAINT]
            if targets:
                self.classes[targets[self.rng.integers(len(targets))]] = PAINT

    def texture(self, pixels_per_cell: int = 4) -> np.ndarray:
        """RGB image of the surface, row 0 at the table's low-y edge, column 0 at its low-x edge."""
        image = self.colors[self.classes]
        return np.repeat(np.repeat(image, pixels_per_cell, axis=0), pixels_per_cell, axis=1)
