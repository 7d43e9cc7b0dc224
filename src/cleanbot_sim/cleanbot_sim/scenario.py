"""Scenarios: rooms described in YAML (config/scenarios/<name>.yaml), so adding a room needs no code change.

    description: text
    floor: {min: [x, y], max: [x, y]}              # metres, map frame
    walls:                                          # straight wall segments
      - {from: [x, y], to: [x, y], thickness_m: 0.1, height_m: 1.0}
    boxes:                                          # furniture, cabinets, legs
      - {name: cabinet, center: [x, y], size: [sx, sy, sz], yaw: 0.0}
    robot: {start: [x, y, yaw]}
    dirt:
      cell_size_m: 0.10
      base_rate_per_h: 2.0                          # polluting events per cell and hour everywhere
      regions: [{name: kitchen, min: [x, y], max: [x, y], rate_per_h: 40.0}]
      initial_pollution_h: 1.0                      # hours of pollution spread at start
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from cleanbot_tools.errors import UserError


@dataclass(frozen=True)
class Wall:
    start: tuple[float, float]
    end: tuple[float, float]
    thickness_m: float = 0.10
    height_m: float = 1.0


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
    if not path.is_file():
        raise UserError(f"scenario file '{path}' does not exist")
    try:
        data = yaml.safe_load(path.read_text())
        return _parse(path.stem, data)
    except yaml.YAMLError as exc:
        raise UserError(f"scenario file '{path}': invalid YAML: {getattr(exc, 'problem', exc)}") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise UserError(f"scenario file '{path}': {type(exc).__name__}: {exc}") from None


def _pair(value, what: str) -> tuple[float, float]:
    x, y = (float(v) for v in value)
    if not (np.isfinite(x) and np.isfinite(y)):
        raise ValueError(f"{what} must be finite, got {value}")
    return x, y


def _parse(name: str, data: dict) -> Scenario:
    if not isinstance(data, dict):
        raise ValueError("expected a mapping at the top level")
    floor = data["floor"]
    walls = tuple(Wall(_pair(w["from"], "wall from"), _pair(w["to"], "wall to"), float(w.get("thickness_m", 0.1)),
                       float(w.get("height_m", 1.0))) for w in data.get("walls") or ())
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
    start = tuple(float(v) for v in (data.get("robot") or {}).get("start", (0.0, 0.0, 0.0)))
    if len(start) != 3:
        raise ValueError("robot start must be [x, y, yaw]")
    cell = float(dirt.get("cell_size_m", 0.10))
    if cell <= 0:
        raise ValueError("dirt cell_size_m must be positive")
    return Scenario(name=name, description=str(data.get("description", "")), floor_min=_pair(floor["min"], "floor min"),
                    floor_max=_pair(floor["max"], "floor max"), walls=walls, boxes=boxes, robot_start=start,
                    dirt_cell_size_m=cell, dirt_base_rate_per_h=float(dirt.get("base_rate_per_h", 0.0)),
                    dirt_regions=regions, initial_pollution_h=float(dirt.get("initial_pollution_h", 0.0)))
