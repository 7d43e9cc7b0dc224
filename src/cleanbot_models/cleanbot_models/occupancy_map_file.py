"""Occupancy grids on disk in the map_server format (<name>.yaml + <name>.pgm): what map_builder writes and what a
scenario's recorded map (robot_map) is read from. Cells are nav_msgs/OccupancyGrid values, [row, col] = [y, x]."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cleanbot_models.grid import GridGeometry
from cleanbot_tools.errors import UserError
from cleanbot_tools.files import atomic_path, atomic_write
from cleanbot_tools.yaml_file import read_yaml

UNKNOWN, FREE, OCCUPIED = -1, 0, 100   # nav_msgs/OccupancyGrid cell values
_PGM_FREE, _PGM_UNKNOWN, _PGM_OCCUPIED = 254, 205, 0
# map_saver's free_thresh: grey 205 is p = 50/255 = 0.19608, just above it, so it reads back as unknown (with 0.25,
# as this writer had it, map_server and nav2 read every unknown cell as free).
FREE_THRESH = 0.196


def check_occupancy_grid_path(path: str | Path) -> Path:
    """The path as a Path if an occupancy grid can be written there by name, else ValueError (asked before the
    map it is made from is built)."""
    path = Path(path)
    if path.suffix != ".yaml":
        raise ValueError(f"occupancy grids are written as <name>.yaml + <name>.pgm, got '{path.name}'")
    return path


def write_occupancy_grid(grid: np.ndarray, origin_xy, resolution_m: float, path: str | Path) -> None:
    """A PGM image (occupied black, free white, unknown grey; first row = top = max y) and a YAML file beside it
    with resolution and origin."""
    path = check_occupancy_grid_path(path)
    image = np.full(grid.shape, _PGM_UNKNOWN, np.uint8)
    image[grid == FREE], image[grid == OCCUPIED] = _PGM_FREE, _PGM_OCCUPIED
    image = image[::-1]
    pgm = path.with_suffix(".pgm")
    with atomic_path(pgm) as tmp:
        with open(tmp, "wb") as f:
            f.write(f"P5\n{image.shape[1]} {image.shape[0]}\n255\n".encode())
            f.write(image.tobytes())
    with atomic_write(path) as f:
        f.write(f"image: {pgm.name}\nmode: trinary\nresolution: {resolution_m}\n"
                f"origin: [{origin_xy[0]}, {origin_xy[1]}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
                f"free_thresh: {FREE_THRESH}\n")


def _read_pgm(path: Path) -> np.ndarray:
    """A binary (P5, 8-bit) PGM image, rows top to bottom."""
    data = path.read_bytes()
    tokens, position = [], 0
    while len(tokens) < 4:          # magic, width, height, maxval; '#' starts a comment to the end of its line
        while position < len(data) and data[position:position + 1].isspace():
            position += 1
        if data[position:position + 1] == b"#":
            position = data.index(b"\n", position)
            continue
        end = position
        while end < len(data) and not data[end:end + 1].isspace():
            end += 1
        tokens.append(data[position:end])
        position = end
    magic, width, height, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    if magic != b"P5" or maxval > 255:
        raise UserError(f"{path}: only binary 8-bit PGM images (P5, maxval <= 255) are read, got {magic!r} "
                        f"maxval {maxval}")
    pixels = np.frombuffer(data, np.uint8, width * height, position + 1)
    return pixels.reshape(height, width)


def read_occupancy_grid(path: str | Path) -> tuple[GridGeometry, np.ndarray]:
    """(geometry, cells) of a map_server YAML and its PGM image, by the YAML's thresholds on the occupancy
    probability (negate 0: p = (255 - pixel) / 255); 'trinary' and 'scale' read alike, as free / occupied /
    unknown. A rotated origin (yaw != 0) is refused: the grids here are axis-aligned."""
    path = Path(path)
    meta = read_yaml(path, "map file")
    try:
        image_path = path.parent / meta["image"]
        resolution = float(meta["resolution"])
        origin = [float(v) for v in meta["origin"]]
        occupied_thresh, free_thresh = float(meta["occupied_thresh"]), float(meta["free_thresh"])
        negate = int(meta.get("negate", 0))
    except (KeyError, TypeError, ValueError) as error:
        raise UserError(f"{path}: not a map_server map (needs image, resolution, origin, occupied_thresh, "
                        f"free_thresh): {error}") from None
    if len(origin) < 2 or (len(origin) > 2 and not math.isclose(origin[2], 0.0, abs_tol=1e-9)):
        raise UserError(f"{path}: origin must be [x, y, 0.0] (a rotated map is not supported), got {origin}")
    if not image_path.is_file():
        raise UserError(f"{path}: its image {image_path} does not exist")
    image = _read_pgm(image_path)[::-1].astype(float)      # row 0 = min y
    p = image / 255.0 if negate else (255.0 - image) / 255.0
    cells = np.full(image.shape, UNKNOWN, np.int8)
    cells[p > occupied_thresh] = OCCUPIED
    cells[p < free_thresh] = FREE
    geometry = GridGeometry(resolution, image.shape[1], image.shape[0], origin[0], origin[1])
    return geometry, cells
