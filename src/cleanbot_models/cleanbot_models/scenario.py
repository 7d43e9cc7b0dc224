"""Scenarios: rooms described in YAML (config/scenarios/<name>.yaml), so adding a room needs no code change.

This is the scene description every package shares: the simulator builds its pybullet world from it, the arm
planner its collision scene, and find_scenario is the one lookup by name.

    description: text
    floor: {min: [x, y], max: [x, y]}              # metres, map frame
    walls:                                          # straight wall segments
      - {from: [x, y], to: [x, y], thickness_m: 0.1, height_m: 2.5}
    boxes:                                          # furniture, cabinets, legs
      - {name: cabinet, center: [x, y], size: [sx, sy, sz], yaw: 0.0}
    robot: {start: [x, y, yaw]}                     # the vacuum robot; or, for the PR2:
    robot: {type: pr2, base: [x, y, yaw], torso_m: 0.2, head_pan_tilt: [0.0, 0.7], arm_start: [7 joint values]}
    dock: [x, y, yaw]                               # vacuum robot: its dock, on free floor (default: robot start)
    table: {center: [x, y], size: [sx, sy], height_m: 0.6, cell_size_m: 0.02, cloth_colors: [[r, g, b], ...],
            paint_color: [r, g, b], paint_spots: 6, spot_radius_m: 0.05, p_remove_paint: 0.93, seed: 0,
            smear_probability: 0.0, image_noise_std: 0.0}   # the last two: noise of Fig. 5.5b (TableSetup)
    objects:                                        # solid parts of objects to cover (boxes, upright cylinders)
      - {name: seat, kind: box, center: [x, y, z], size: [sx, sy, sz], rpy: [0, 0, 0], color: [r, g, b]}
      - {name: wheel, kind: cylinder, center: [x, y, z], size: [radius, length], rpy: [1.57, 0, 0]}
    dirt:
      cell_size_m: 0.10
      base_rate_per_h: 2.0                          # polluting events per cell and hour everywhere
      regions: [{name: kitchen, min: [x, y], max: [x, y], rate_per_h: 40.0}]
      initial_pollution_h: 1.0                      # hours of pollution spread at start
      p_clean: 0.8                                  # chance the unit removes a speck it passes (Eq. 7.4; 0.8)
    appearance:                                     # what the RGB camera sees (see textures.py)
      floor: {texture: tiles, color: [180, 170, 150]}
      walls: {texture: posters, color: [210, 205, 195]}
      boxes: {texture: noise, color: [120, 90, 60]}
    robot_map: maps/recorded.yaml                   # optional: the map the robot is given (map_server YAML, relative
                                                    # to this file; e.g. one our SLAM recorded), instead of the walls
    base: other_scenario                            # optional: start from that scenario, override the keys given
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from cleanbot_tools.errors import UserError
from cleanbot_tools.yaml_file import read_yaml

# The surface textures a scenario's appearance may name (the simulator's textures.py draws each of them).
TEXTURE_KINDS = ("posters", "sparse", "noise", "stripes", "tiles", "plain")
# The parts that make up each object to cover (config/scenarios/objects.yaml). The toy car's stand is an obstacle,
# not part of the car.
SCENARIO_OBJECTS = {"chair": ("chair_seat", "chair_back", "chair_leg_1", "chair_leg_2", "chair_leg_3", "chair_leg_4"),
                    "toy_car": ("car_body", "car_cabin", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")}
# Scenario name the arm planner and its benchmarks use when none is given.
DEFAULT_PR2_SCENARIO = "objects"
# The probability that the vacuum's unit removes a speck it passes (Eq. 7.4) where a scenario gives none.
DEFAULT_P_CLEAN = 0.8


@dataclass(frozen=True)
class Wall:
    start: tuple[float, float]
    end: tuple[float, float]
    thickness_m: float = 0.10
    height_m: float = 2.5


@dataclass(frozen=True)
class Box:
    name: str
    center: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True)
class DirtRegion:
    name: str
    min_xy: tuple[float, float]
    max_xy: tuple[float, float]
    rate_per_h: float


@dataclass(frozen=True)
class ObjectPart:
    name: str
    kind: str                      # "box" (size: sx, sy, sz) or "cylinder" (size: radius, length)
    center: tuple[float, float, float]
    size: tuple[float, ...]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rgb: tuple[float, float, float] = (0.6, 0.6, 0.6)


@dataclass(frozen=True)
class Pr2Setup:
    base_xy_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torso_m: float = 0.2
    head_pan_tilt: tuple[float, float] = (0.0, 0.7)
    arm_start: tuple[float, ...] = (-0.5, 0.3, -0.5, -1.6, 0.0, -1.0, 0.0)


@dataclass(frozen=True)
class TableSetup:
    center_xy: tuple[float, float] = (0.75, -0.2)
    size_xy: tuple[float, float] = (0.8, 0.8)
    height_m: float = 0.6
    cell_size_m: float = 0.02
    cloth_colors: tuple[tuple[int, int, int], ...] = ((245, 245, 240),)   # one colour, or two (left | right halves)
    paint_color: tuple[int, int, int] = (230, 120, 30)
    paint_spots: int = 6
    spot_radius_m: float = 0.05
    p_remove_paint: float = 0.93
    seed: int = 0
    # The noise behind the off-diagonal entries of the learned wiping transitions (thesis Fig. 5.5b); 0 = none.
    # smear_probability: the chance that a wipe which removes a cell's paint smears it onto one 4-neighbour that
    # is not paint. image_noise_std: zero-mean Gaussian noise (0..255 units) on every RGB channel of every image.
    smear_probability: float = 0.0
    image_noise_std: float = 0.0

    def __post_init__(self):
        if not 0.0 <= self.smear_probability <= 1.0:   # also refuses NaN
            raise ValueError(f"table smear_probability must be a probability in [0, 1], got {self.smear_probability!r}")
        if not 0.0 <= self.image_noise_std < float("inf"):
            raise ValueError(f"table image_noise_std must be a finite standard deviation >= 0 (0..255 units), "
                             f"got {self.image_noise_std!r}")

    @property
    def top_z(self) -> float:
        return self.height_m


@dataclass(frozen=True)
class SurfaceLook:
    texture: str = "plain"
    color: tuple[int, int, int] = (200, 200, 200)


@dataclass(frozen=True)
class Appearance:
    floor: SurfaceLook = SurfaceLook("tiles", (180, 170, 150))
    walls: SurfaceLook = SurfaceLook("posters", (210, 205, 195))
    boxes: SurfaceLook = SurfaceLook("noise", (120, 90, 60))


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    floor_min: tuple[float, float]
    floor_max: tuple[float, float]
    walls: tuple[Wall, ...]
    boxes: tuple[Box, ...]
    robot_start: tuple[float, float, float]
    dirt_cell_size_m: float
    dirt_base_rate_per_h: float
    dirt_regions: tuple[DirtRegion, ...]
    initial_pollution_h: float
    appearance: Appearance = Appearance()
    objects: tuple[ObjectPart, ...] = ()
    pr2: Pr2Setup | None = None
    table: TableSetup | None = None
    dock: tuple[float, float, float] | None = None     # vacuum robot (None for the PR2): x, y, yaw in the map
    dirt_p_clean: float = DEFAULT_P_CLEAN
    robot_map: Path | None = None      # a recorded map the robot localises and plans on (None: the walls rasterised)


def obstacle_boxes(scenario: Scenario) -> list[tuple[tuple[float, float], tuple[float, float, float], float]]:
    """(centre xy, size xyz, yaw) of every wall and piece of furniture: the one description of the solid scene."""
    return _solid_boxes(scenario.walls, scenario.boxes)


def _solid_boxes(walls, boxes) -> list[tuple[tuple[float, float], tuple[float, float, float], float]]:
    solids = []
    for wall in walls:
        (x0, y0), (x1, y1) = wall.start, wall.end
        # Walls overlap by half their thickness at each end, so corners are closed.
        length = float(np.hypot(x1 - x0, y1 - y0)) + wall.thickness_m
        solids.append((((x0 + x1) / 2, (y0 + y1) / 2), (length, wall.thickness_m, wall.height_m),
                       float(np.arctan2(y1 - y0, x1 - x0))))
    for box in boxes:
        solids.append((box.center, box.size, box.yaw))
    return solids


def object_parts(scenario: Scenario, object_name: str) -> list[ObjectPart]:
    """The parts of a named object: a key of SCENARIO_OBJECTS, or one part's own name."""
    by_name = {part.name: part for part in scenario.objects}
    if object_name in SCENARIO_OBJECTS:
        names = SCENARIO_OBJECTS[object_name]
    elif object_name in by_name:
        names = (object_name,)
    else:
        known = ", ".join(scenario_object_names(scenario) + sorted(by_name)) or "none"
        raise ValueError(f"scenario '{scenario.name}' has no object '{object_name}' (known: {known})")
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ValueError(f"scenario '{scenario.name}' lacks the parts {missing} of '{object_name}'")
    return [by_name[n] for n in names]


def scenario_object_names(scenario: Scenario) -> list[str]:
    """The SCENARIO_OBJECTS whose parts are all in the scenario."""
    present = {part.name for part in scenario.objects}
    return [name for name, parts in SCENARIO_OBJECTS.items() if set(parts) <= present]


def part_rotation(part: ObjectPart) -> np.ndarray:
    """The part's rotation matrix; rpy as pybullet's getQuaternionFromEuler reads it: roll about x, then pitch
    about y, then yaw about z, all fixed axes."""
    return Rotation.from_euler("xyz", part.rpy).as_matrix()


def scene_parts(scenario: Scenario, include_floor: bool = True) -> list[ObjectPart]:
    """Every solid of the scenario as ObjectPart boxes and cylinders: walls and furniture (standing on the floor),
    the objects' parts, and optionally the floor as a 5 cm slab below z = 0."""
    parts = []
    for index, (centre, size, yaw) in enumerate(obstacle_boxes(scenario)):
        parts.append(ObjectPart(f"obstacle_{index}", "box", (centre[0], centre[1], size[2] / 2), tuple(size),
                                (0.0, 0.0, yaw)))
    parts.extend(scenario.objects)
    if include_floor:
        (x0, y0), (x1, y1) = scenario.floor_min, scenario.floor_max
        parts.append(ObjectPart("floor", "box", ((x0 + x1) / 2, (y0 + y1) / 2, -0.025), (x1 - x0, y1 - y0, 0.05)))
    return parts


def scenario_search_dirs(extra_dirs=()) -> list[Path]:
    """Where scenarios are looked up, in order: extra_dirs (empty strings skipped), the installed scenarios of
    this package (share/cleanbot_models/scenarios), and config/scenarios of a source checkout above this file."""
    dirs = [Path(d) for d in extra_dirs if str(d)]
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory("cleanbot_models")) / "scenarios")
    except Exception:   # no ament index, or AMENT_PREFIX_PATH unset (plain Python): the source tree below serves
        pass
    dirs += [parent / "config" / "scenarios" for parent in Path(__file__).resolve().parents]
    unique = []
    for folder in dirs:
        if folder.is_dir() and folder not in unique:
            unique.append(folder)
    return unique


def find_scenario(name_or_path: str, extra_dirs=()) -> Scenario:
    """The one scenario lookup of cleanbot: a scenario by name in extra_dirs, then the installed and source-tree
    scenarios (scenario_search_dirs), or by the path of its YAML file. UserError says what is available."""
    return load_scenario(name_or_path, scenario_search_dirs(extra_dirs))


def available_scenarios(search_dirs: list[Path]) -> list[str]:
    return sorted({p.stem for d in search_dirs if d.is_dir() for p in d.glob("*.yaml")})


def load_scenario(name_or_path: str, search_dirs: list[Path]) -> Scenario:
    """A scenario by name (looked up in search_dirs) or by the path of its YAML file."""
    path = Path(name_or_path)
    if path.suffix != ".yaml":
        found = [d / f"{name_or_path}.yaml" for d in search_dirs if (d / f"{name_or_path}.yaml").is_file()]
        if not found:
            known = ", ".join(available_scenarios(search_dirs)) or "none"
            raise UserError(f"unknown scenario '{name_or_path}' (available: {known})")
        path = found[0]
    try:
        data = _read_with_base(path, search_dirs, seen=())
        return _parse(path.stem, data)
    except (KeyError, TypeError, ValueError) as exc:
        raise UserError(f"scenario file '{path}': {type(exc).__name__}: {exc}") from None


def _read_with_base(path: Path, search_dirs: list[Path], seen: tuple) -> dict:
    """The file's mapping on top of its `base` scenario's (recursively); top-level keys replace the base's."""
    data = read_yaml(path, "scenario file")
    if not isinstance(data, dict):
        raise ValueError("expected a mapping at the top level")
    if data.get("robot_map") is not None:     # relative to the file that names it, not to a scenario based on it
        data["robot_map"] = str((path.parent / str(data["robot_map"])).resolve())
    base = data.pop("base", None)
    if base is None:
        return data
    if base in seen:
        raise ValueError(f"scenario base chain loops through '{base}'")
    base_path = next((d / f"{base}.yaml" for d in search_dirs if (d / f"{base}.yaml").is_file()), None)
    if base_path is None:
        raise ValueError(f"base scenario '{base}' not found")
    return {**_read_with_base(base_path, search_dirs, (*seen, base)), **data}


def _look(value, default: SurfaceLook) -> SurfaceLook:
    if value is None:
        return default
    texture = str(value.get("texture", default.texture))
    if texture not in TEXTURE_KINDS:
        raise ValueError(f"unknown texture '{texture}' (known: {', '.join(TEXTURE_KINDS)})")
    color = tuple(int(v) for v in value.get("color", default.color))
    if len(color) != 3 or not all(0 <= v <= 255 for v in color):
        raise ValueError(f"a colour is [r, g, b] in 0..255, got {value.get('color')}")
    return SurfaceLook(texture, color)


def _pair(value, what: str) -> tuple[float, float]:
    x, y = (float(v) for v in value)
    if not (np.isfinite(x) and np.isfinite(y)):
        raise ValueError(f"{what} must be finite, got {value}")
    return x, y


def _dock(value, start, floor_min, floor_max, walls, boxes) -> tuple[float, float, float]:
    """The vacuum robot's dock: [x, y, yaw], finite, on the floor and in no wall or piece of furniture (its centre:
    the simulator warns when the robot's body there touches one). None: the start pose, as given."""
    if value is None:
        return start
    try:
        dock = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"dock must be [x, y, yaw], got {value!r}") from None
    if len(dock) != 3 or not all(np.isfinite(dock)):
        raise ValueError(f"dock must be [x, y, yaw] of finite numbers, got {value!r}")
    x, y, _ = dock
    if not (floor_min[0] <= x <= floor_max[0] and floor_min[1] <= y <= floor_max[1]):
        raise ValueError(f"dock ({x:g}, {y:g}) is outside the floor [{floor_min[0]:g}, {floor_max[0]:g}] x "
                         f"[{floor_min[1]:g}, {floor_max[1]:g}]")
    for index, (centre, size, yaw) in enumerate(_solid_boxes(walls, boxes)):
        # The dock in the box's own frame: inside when within half its size on both axes.
        dx, dy = x - centre[0], y - centre[1]
        u, v = np.cos(yaw) * dx + np.sin(yaw) * dy, -np.sin(yaw) * dx + np.cos(yaw) * dy
        if abs(u) <= size[0] / 2 and abs(v) <= size[1] / 2:
            if index < len(walls):
                (x0, y0), (x1, y1) = walls[index].start, walls[index].end
                what = f"wall {index + 1} (from ({x0:g}, {y0:g}) to ({x1:g}, {y1:g}))"
            else:
                what = f"box '{boxes[index - len(walls)].name}'"
            raise ValueError(f"dock ({x:g}, {y:g}) is inside {what}")
    return dock


def _p_clean(value) -> float:
    p_clean = float(value)
    if not 0.0 <= p_clean <= 1.0:   # also refuses NaN
        raise ValueError(f"dirt p_clean must be a probability in [0, 1], got {value!r}")
    return p_clean


def _parse(name: str, data: dict) -> Scenario:
    floor = data["floor"]
    walls = tuple(Wall(_pair(w["from"], "wall from"), _pair(w["to"], "wall to"), float(w.get("thickness_m", 0.1)),
                       float(w.get("height_m", 2.5))) for w in data.get("walls") or ())
    boxes = tuple(Box(str(b.get("name", f"box{i}")), _pair(b["center"], "box center"),
                      tuple(float(v) for v in b["size"]), float(b.get("yaw", 0.0)))
                  for i, b in enumerate(data.get("boxes") or ()))
    for box in boxes:
        if len(box.size) != 3 or min(box.size) <= 0:
            raise ValueError(f"box '{box.name}' needs a positive size [sx, sy, sz]")
    dirt = data.get("dirt") or {}
    regions = tuple(DirtRegion(str(r.get("name", f"region{i}")), _pair(r["min"], "region min"),
                               _pair(r["max"], "region max"), float(r["rate_per_h"]))
                    for i, r in enumerate(dirt.get("regions") or ()))
    robot = data.get("robot") or {}
    start = tuple(float(v) for v in robot.get("start", (0.0, 0.0, 0.0)))
    if len(start) != 3:
        raise ValueError("robot start must be [x, y, yaw]")
    cell = float(dirt.get("cell_size_m", 0.10))
    if cell <= 0:
        raise ValueError("dirt cell_size_m must be positive")
    floor_min, floor_max = _pair(floor["min"], "floor min"), _pair(floor["max"], "floor max")
    pr2 = _pr2(robot) if robot.get("type", "vacuum") == "pr2" else None
    if pr2 is not None and data.get("dock") is not None:
        raise ValueError("dock is for the vacuum robot; this scenario's robot is the PR2")
    dock = None if pr2 is not None else _dock(data.get("dock"), start, floor_min, floor_max, walls, boxes)
    return Scenario(name=name, description=str(data.get("description", "")), floor_min=floor_min,
                    floor_max=floor_max, walls=walls, boxes=boxes, robot_start=start,
                    dirt_cell_size_m=cell, dirt_base_rate_per_h=float(dirt.get("base_rate_per_h", 0.0)),
                    dirt_regions=regions, initial_pollution_h=float(dirt.get("initial_pollution_h", 0.0)),
                    appearance=_appearance(data.get("appearance") or {}),
                    objects=tuple(_object_part(o, i) for i, o in enumerate(data.get("objects") or ())),
                    pr2=pr2, table=_table(data["table"]) if data.get("table") else None, dock=dock,
                    dirt_p_clean=_p_clean(dirt.get("p_clean", DEFAULT_P_CLEAN)),
                    robot_map=_robot_map(data.get("robot_map")))


def _robot_map(value) -> Path | None:
    if value is None:
        return None
    path = Path(value)
    if path.suffix != ".yaml" or not path.is_file():
        raise ValueError(f"robot_map must name a map_server YAML file that exists, got '{path}'")
    return path


def _object_part(data: dict, index: int) -> ObjectPart:
    kind = str(data.get("kind", "box"))
    size = tuple(float(v) for v in data["size"])
    if kind not in ("box", "cylinder") or len(size) != (3 if kind == "box" else 2) or min(size) <= 0:
        raise ValueError(
            f"object part {index}: a box needs size [sx, sy, sz], a cylinder [radius, length], all positive"
        )
    color = tuple(int(v) / 255.0 for v in data.get("color", (150, 150, 150)))
    return ObjectPart(str(data.get("name", f"part{index}")), kind, tuple(float(v) for v in data["center"]), size,
                      tuple(float(v) for v in data.get("rpy", (0.0, 0.0, 0.0))), color)


def _pr2(data: dict) -> Pr2Setup:
    default = Pr2Setup()
    arm = tuple(float(v) for v in data.get("arm_start", default.arm_start))
    if len(arm) != 7:
        raise ValueError("robot arm_start needs the 7 right-arm joint values")
    return Pr2Setup(
        tuple(float(v) for v in data.get("base", default.base_xy_yaw)),
        float(data.get("torso_m", default.torso_m)),
        tuple(float(v) for v in data.get("head_pan_tilt", default.head_pan_tilt)),
        arm,
    )


def _table(data: dict) -> TableSetup:
    default = TableSetup()
    cloth = tuple(tuple(int(c) for c in color) for color in data.get("cloth_colors", default.cloth_colors))
    if not 1 <= len(cloth) <= 2:
        raise ValueError("a table cloth has one or two colours")
    return TableSetup(center_xy=_pair(data.get("center", default.center_xy), "table center"),
                      size_xy=_pair(data.get("size", default.size_xy), "table size"),
                      height_m=float(data.get("height_m", default.height_m)),
                      cell_size_m=float(data.get("cell_size_m", default.cell_size_m)), cloth_colors=cloth,
                      paint_color=tuple(int(c) for c in data.get("paint_color", default.paint_color)),
                      paint_spots=int(data.get("paint_spots", default.paint_spots)),
                      spot_radius_m=float(data.get("spot_radius_m", default.spot_radius_m)),
                      p_remove_paint=float(data.get("p_remove_paint", default.p_remove_paint)),
                      seed=int(data.get("seed", default.seed)),
                      smear_probability=float(data.get("smear_probability", default.smear_probability)),
                      image_noise_std=float(data.get("image_noise_std", default.image_noise_std)))


def _appearance(data: dict) -> Appearance:
    default = Appearance()
    return Appearance(_look(data.get("floor"), default.floor), _look(data.get("walls"), default.walls),
                      _look(data.get("boxes"), default.boxes))
