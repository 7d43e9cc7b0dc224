"""The scene the arm moves in, as collision geometry: the boxes and cylinders of a scenario in coal (the collision
library that ships with pinocchio), queried with a tool geometry at a pose.

The Euclidean graph checks the sponge against it along every edge (Sec. 4.1.2), the arm-link check (arm_collision)
the arm's meshes, and the executed motion both (executed_motion). The scene comes from the scenario description
(cleanbot_models.scenario.scene_parts): walls, furniture, the objects' parts and the floor, as a real robot would
take them from its map of the room.
"""
from __future__ import annotations

import coal
import numpy as np

from cleanbot_models.scenario import ObjectPart, Scenario, part_rotation, scene_parts


class CollisionScene:
    """Boxes and cylinders (ObjectPart, as in the scenario files) in coal, queried with a box-shaped tool."""

    def __init__(self, parts: list[ObjectPart]):
        self.names, self._geometries, self._transforms, low, high = [], [], [], [], []
        for part in parts:
            if part.kind == "box":
                geometry = coal.Box(*part.size)
            elif part.kind == "cylinder":
                geometry = coal.Cylinder(part.size[0], part.size[1])   # both: axis along local z, centred
            else:
                raise ValueError(f"part '{part.name}': unknown kind '{part.kind}' (box or cylinder)")
            transform = coal.Transform3s(part_rotation(part), np.asarray(part.center, float))
            shape = coal.CollisionObject(geometry, transform)
            shape.computeAABB()
            box = shape.getAABB()
            self.names.append(part.name)
            self._geometries.append(geometry)
            self._transforms.append(transform)
            low.append(np.array(box.min_))
            high.append(np.array(box.max_))
        self._low = np.array(low).reshape(-1, 3)
        self._high = np.array(high).reshape(-1, 3)
        self._request = coal.CollisionRequest()

    @classmethod
    def from_scenario(cls, scenario: Scenario, include_floor: bool = True) -> CollisionScene:
        return cls(scene_parts(scenario, include_floor))

    @property
    def box_low(self) -> np.ndarray:
        """(parts, 3) lower corners of the parts' axis-aligned bounding boxes."""
        return self._low

    @property
    def box_high(self) -> np.ndarray:
        return self._high

    def near(self, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """Indices of the parts whose bounding boxes overlap [low, high]."""
        return np.flatnonzero(np.all(self._low <= high, axis=1) & np.all(self._high >= low, axis=1))

    def near_each(self, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """(n, parts) mask: the parts whose bounding boxes overlap each of the n boxes [low[k], high[k]]."""
        low, high = np.asarray(low, float).reshape(-1, 3), np.asarray(high, float).reshape(-1, 3)
        return (np.all(self._low[None] <= high[:, None], axis=2)
                & np.all(self._high[None] >= low[:, None], axis=2))

    def colliding(self, tool: coal.CollisionGeometry, rotation: np.ndarray, position: np.ndarray,
                  candidates: np.ndarray | None = None) -> list[str]:
        """Names of the parts the tool (a coal geometry at rotation, position) intersects."""
        tool_transform = coal.Transform3s(rotation, position)
        hits = []
        for index in (range(len(self.names)) if candidates is None else candidates):
            result = coal.CollisionResult()
            if coal.collide(tool, tool_transform, self._geometries[index], self._transforms[index],
                            self._request, result):
                hits.append(self.names[index])
        return hits
