"""The pybullet world of a scenario: static walls and furniture, and the vacuum robot's body for bumper checks.

The robot moves kinematically (its pose is integrated exactly and set, see diff_drive.py); pybullet answers
whether that pose collides with the scene, which is what the bumper reports.
"""
from __future__ import annotations

import math

from cleanbot_sim.bullet import pybullet as p

from cleanbot_sim.scenario import Scenario

ROBOT_RADIUS_M = 0.17   # Roomba 560: 0.34 m diameter
ROBOT_HEIGHT_M = 0.09


class BulletWorld:
    def __init__(self, scenario: Scenario):
        self.client = p.connect(p.DIRECT)
        self.obstacles: list[int] = []
        for wall in scenario.walls:
            (x0, y0), (x1, y1) = wall.start, wall.end
            length = math.hypot(x1 - x0, y1 - y0)
            self._add_box(((x0 + x1) / 2, (y0 + y1) / 2), (length + wall.thickness_m, wall.thickness_m, wall.height_m),
                          math.atan2(y1 - y0, x1 - x0))
        for box in scenario.boxes:
            self._add_box(box.center, box.size, box.yaw)
        shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=ROBOT_RADIUS_M, height=ROBOT_HEIGHT_M,
                                       physicsClientId=self.client)
        self.robot = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape,
                                       basePosition=(0, 0, ROBOT_HEIGHT_M / 2 + 0.01), physicsClientId=self.client)

    def _add_box(self, center, size, yaw) -> None:
        half = [s / 2 for s in size]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        body = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape,
                                 basePosition=(center[0], center[1], half[2]),
                                 baseOrientation=p.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=self.client)
        self.obstacles.append(body)

    def collides(self, pose: tuple[float, float, float]) -> bool:
        """Whether the robot's body at (x, y, yaw) touches a wall or piece of furniture."""
        p.resetBasePositionAndOrientation(self.robot, (pose[0], pose[1], ROBOT_HEIGHT_M / 2 + 0.01),
                                          p.getQuaternionFromEuler((0, 0, pose[2])), physicsClientId=self.client)
        # Contact points are never computed between two static bodies, so ask for closest points instead, and
        # only against the bodies whose bounding boxes overlap the robot's.
        low, high = p.getAABB(self.robot, physicsClientId=self.client)
        candidates = {body for body, _link in p.getOverlappingObjects(low, high, physicsClientId=self.client) or ()}
        candidates.discard(self.robot)
        return any(p.getClosestPoints(self.robot, body, distance=0.0, physicsClientId=self.client)
                   for body in candidates)

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)
