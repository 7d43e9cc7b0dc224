"""The pybullet world of a scenario: walls and furniture, the vacuum robot's body, the camera and the laser.

The robot moves kinematically (its pose is integrated exactly and set, see diff_drive.py); pybullet answers
whether that pose collides with the scene (the bumper), renders the RGB-D camera and casts the laser rays.
"""
from __future__ import annotations

import math

import numpy as np

from cleanbot_models.scenario import Scenario, SurfaceLook, obstacle_boxes
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.camera import CameraIntrinsics, metric_depth, projection_matrix, view_matrix
from cleanbot_sim.textures import texture_file

ROBOT_RADIUS_M = 0.17   # Roomba 560: 0.34 m diameter
ROBOT_HEIGHT_M = 0.09
TILE_M = 1.0            # long surfaces are drawn as tiles of this size, so textures keep their detail


class BulletWorld:
    def __init__(self, scenario: Scenario, visuals: bool = False, with_vacuum: bool = True):
        self.client = p.connect(p.DIRECT)
        self._textures: dict[tuple, int] = {}
        self.obstacles: list[int] = []
        look = scenario.appearance
        for index, (center, size, yaw) in enumerate(obstacle_boxes(scenario)):
            is_wall = index < len(scenario.walls)
            self._add_collision_box(center, size, yaw)
            if visuals:
                self._add_visual_tiles(center, size, yaw, look.walls if is_wall else look.boxes, seed=index)
        if visuals:
            (x0, y0), (x1, y1) = scenario.floor_min, scenario.floor_max
            self._add_visual_tiles(((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0, 0.002), 0.0, look.floor,
                                   seed=10_000, z_bottom=-0.002)
        for shape in scenario.objects:
            self._add_object(shape)
        if not with_vacuum:
            self.robot = None
            return
        shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=ROBOT_RADIUS_M, height=ROBOT_HEIGHT_M,
                                       physicsClientId=self.client)
        visual = p.createVisualShape(p.GEOM_CYLINDER, radius=ROBOT_RADIUS_M, length=ROBOT_HEIGHT_M,
                                     rgbaColor=(0.2, 0.2, 0.2, 1), physicsClientId=self.client) if visuals else -1
        self.robot = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape, baseVisualShapeIndex=visual,
                                       basePosition=(0, 0, ROBOT_HEIGHT_M / 2 + 0.01), physicsClientId=self.client)

    def _add_collision_box(self, center, size, yaw) -> None:
        half = [s / 2 for s in size]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        self.obstacles.append(p.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=shape, basePosition=(center[0], center[1], half[2]),
            baseOrientation=p.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=self.client))

    def _add_object(self, shape) -> None:
        """A solid, coloured part of an object to be covered (a box or an upright cylinder)."""
        client = self.client
        if shape.kind == "box":
            half = [v / 2 for v in shape.size]
            collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
            visual = p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=(*shape.rgb, 1), physicsClientId=client
            )
        else:
            radius, length = shape.size[0], shape.size[1]
            collision = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=length, physicsClientId=client)
            visual = p.createVisualShape(p.GEOM_CYLINDER, radius=radius, length=length, rgbaColor=(*shape.rgb, 1),
                                         physicsClientId=client)
        self.obstacles.append(p.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=collision, baseVisualShapeIndex=visual, basePosition=shape.center,
            baseOrientation=p.getQuaternionFromEuler(shape.rpy), physicsClientId=client))

    def _add_visual_tiles(self, center, size, yaw, look: SurfaceLook, seed: int, z_bottom: float = 0.0) -> None:
        """Visual-only boxes of at most TILE_M along x and y, each textured."""
        nx, ny = max(1, math.ceil(size[0] / TILE_M - 1e-9)), max(1, math.ceil(size[1] / TILE_M - 1e-9))
        nz = max(1, math.ceil(size[2] / TILE_M - 1e-9))
        tile = (size[0] / nx, size[1] / ny, size[2] / nz)
        c, s = math.cos(yaw), math.sin(yaw)
        quaternion = p.getQuaternionFromEuler((0, 0, yaw))
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=[t / 2 for t in tile], physicsClientId=self.client)
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    dx, dy = (i + 0.5) * tile[0] - size[0] / 2, (j + 0.5) * tile[1] - size[1] / 2
                    position = (
                        center[0] + c * dx - s * dy,
                        center[1] + s * dx + c * dy,
                        z_bottom + (k + 0.5) * tile[2],
                    )
                    body = p.createMultiBody(baseMass=0, baseVisualShapeIndex=visual, basePosition=position,
                                             baseOrientation=quaternion, physicsClientId=self.client)
                    texture = self._texture(look, seed * 1000 + i * 100 + j * 10 + k)
                    p.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=(1, 1, 1, 1),
                                        physicsClientId=self.client)

    def _texture(self, look: SurfaceLook, seed: int) -> int:
        # Plain and repetitive looks are the same on every tile; the rich ones differ per tile.
        key = (look.texture, look.color, seed if look.texture in ("posters", "noise") else 0)
        if key not in self._textures:
            path = texture_file(look.texture, key[2], look.color)
            self._textures[key] = p.loadTexture(str(path), physicsClientId=self.client)
        return self._textures[key]

    def set_robot_pose(self, pose: tuple[float, float, float]) -> None:
        p.resetBasePositionAndOrientation(self.robot, (pose[0], pose[1], ROBOT_HEIGHT_M / 2 + 0.01),
                                          p.getQuaternionFromEuler((0, 0, pose[2])), physicsClientId=self.client)

    def collides(self, pose: tuple[float, float, float]) -> bool:
        """Whether the robot's body at (x, y, yaw) touches a wall or piece of furniture."""
        self.set_robot_pose(pose)
        # Contact points are never computed between two static bodies, so ask for closest points instead, and
        # only against the bodies whose bounding boxes overlap the robot's.
        low, high = p.getAABB(self.robot, physicsClientId=self.client)
        candidates = {body for body, _link in p.getOverlappingObjects(low, high, physicsClientId=self.client) or ()}
        candidates.discard(self.robot)
        return any(p.getClosestPoints(self.robot, body, distance=0.0, physicsClientId=self.client)
                   for body in candidates)

    def cast_rays(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Hit fraction along each ray (1.0 where nothing is hit)."""
        results = p.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=self.client)
        return np.array([1.0 if hit[0] < 0 else hit[2] for hit in results])

    def render(self, intrinsics: CameraIntrinsics, world_from_optical: np.ndarray, near_m: float, far_m: float,
               renderer: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and metric depth (H, W) float32 (NaN: nothing within far_m) of the camera."""
        _, _, rgba, depth_buffer, _ = p.getCameraImage(
            intrinsics.width, intrinsics.height, viewMatrix=view_matrix(world_from_optical),
            projectionMatrix=projection_matrix(intrinsics, near_m, far_m),
            renderer=p.ER_TINY_RENDERER if renderer is None else renderer,
            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self.client)
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(intrinsics.height, intrinsics.width, 4)
        depth = metric_depth(np.asarray(depth_buffer).reshape(intrinsics.height, intrinsics.width), near_m, far_m)
        return np.ascontiguousarray(rgba[:, :, :3]), depth

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)
