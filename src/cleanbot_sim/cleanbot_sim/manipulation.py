"""The PR2's world as one object: the scene, the table with its cloth and paint, objects, the PR2 holding a
sponge, and its head RGB-D camera (no ROS here; the sim node schedules it)."""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from cleanbot_models.pr2 import Sponge
from cleanbot_models.scenario import Scenario
from cleanbot_sim.bullet import pybullet as p
from cleanbot_sim.camera import CameraIntrinsics
from cleanbot_sim.pr2 import Pr2
from cleanbot_sim.table_surface import TableSurface
from cleanbot_sim.textures import texture_folder
from cleanbot_sim.world import BulletWorld


@dataclass(frozen=True)
class ManipulationConfig:
    rate_hz: float = 50.0
    camera: CameraIntrinsics = field(default_factory=lambda: CameraIntrinsics.from_vertical_fov(320, 240, 45.6))
    camera_near_m: float = 0.3
    camera_far_m: float = 5.0
    sponge: Sponge = Sponge()
    contact_tolerance_m: float = 0.01


class ManipulationSimulation:
    def __init__(self, scenario: Scenario, config: ManipulationConfig = ManipulationConfig(), seed: int = 0):
        if scenario.pr2 is None:
            raise ValueError(f"scenario '{scenario.name}' has no PR2 (robot: {{type: pr2, ...}})")
        self.scenario, self.config = scenario, config
        self.rng = np.random.default_rng(seed)
        self.world = BulletWorld(scenario, visuals=True, with_vacuum=False)
        client = self.world.client
        setup = scenario.pr2
        self.pr2 = Pr2(client, setup.base_xy_yaw, setup.torso_m, setup.head_pan_tilt, setup.arm_start)
        self.table = TableSurface(scenario.table, self.rng) if scenario.table else None
        self._table_texture_version = -1
        if self.table is not None:
            self._build_table()
        self._sponge_body = p.createMultiBody(
            baseMass=0, baseVisualShapeIndex=p.createVisualShape(
                p.GEOM_BOX, halfExtents=(config.sponge.face_size[0] / 2, config.sponge.face_size[1] / 2,
                                         config.sponge.thickness_m / 2), rgbaColor=(0.95, 0.85, 0.2, 1),
                physicsClientId=client), physicsClientId=client)
        self._cells_under_sponge = None if self.table is None else np.zeros((self.table.rows, self.table.cols), bool)
        self.time_s = 0.0
        self.wiped_cells = 0
        self.changed_cells = 0
        self._place_sponge()

    @property
    def dt(self) -> float:
        return 1.0 / self.config.rate_hz

    def _build_table(self) -> None:
        s, client = self.scenario.table, self.world.client
        half = (s.size_xy[0] / 2, s.size_xy[1] / 2, (s.height_m - 0.001) / 2)
        p.createMultiBody(
            baseMass=0,
            baseCollisionShapeIndex=p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client),
            baseVisualShapeIndex=p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=(0.55, 0.4, 0.25, 1), physicsClientId=client
            ),
            basePosition=(s.center_xy[0], s.center_xy[1], half[2]),
            physicsClientId=client,
        )
        # The top is a mesh of its own with explicit texture coordinates: u along x, v along y.
        x0, x1 = -s.size_xy[0] / 2, s.size_xy[0] / 2
        y0, y1 = -s.size_xy[1] / 2, s.size_xy[1] / 2
        vertices = [(x0, y0, 0.0), (x1, y0, 0.0), (x1, y1, 0.0), (x0, y1, 0.0)]
        uvs = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        top = p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=[0, 1, 2, 0, 2, 3], uvs=uvs,
                                  normals=[(0, 0, 1)] * 4, physicsClientId=client)
        self._table_top = p.createMultiBody(
            baseMass=0,
            baseVisualShapeIndex=top,
            basePosition=(s.center_xy[0], s.center_xy[1], s.top_z),
            physicsClientId=client,
        )
        self._refresh_table_texture()

    def _refresh_table_texture(self) -> None:
        if self.table is None or self.table.version == self._table_texture_version:
            return
        path = texture_folder() / f"table-{id(self)}-{self.table.version}.png"
        # pybullet puts an image's first row at v = 1, and TableSurface.texture() starts at the low-y edge (v = 0).
        cv2.imwrite(str(path), cv2.cvtColor(np.flipud(self.table.texture()), cv2.COLOR_RGB2BGR))
        texture = p.loadTexture(str(path), physicsClientId=self.world.client)
        p.changeVisualShape(self._table_top, -1, textureUniqueId=texture, rgbaColor=(1, 1, 1, 1),
                            physicsClientId=self.world.client)
        path.unlink(missing_ok=True)
        self._table_texture_version = self.table.version

    def _place_sponge(self) -> None:
        face = self.config.sponge.face_pose(self.pr2.tool_pose())
        centre = face[:3, 3] - face[:3, 2] * self.config.sponge.thickness_m / 2
        quaternion = _quaternion(face[:3, :3])
        p.resetBasePositionAndOrientation(self._sponge_body, centre.tolist(), quaternion,
                                          physicsClientId=self.world.client)

    def tool_target_over(self, x: float, y: float, height_m: float) -> np.ndarray:
        """The tool pose that holds the sponge face flat, height_m above the table top at (x, y), pointing down."""
        if self.table is None:
            raise ValueError("this scenario has no table")
        target = np.eye(4)
        target[:3, 0] = (0.0, 0.0, -1.0)   # tool x, and with it the sponge face's normal, points down
        target[:3, 1] = (0.0, 1.0, 0.0)
        target[:3, 2] = np.cross(target[:3, 0], target[:3, 1])
        target[:3, 3] = (x, y, self.table.setup.top_z + height_m + self.config.sponge.reach_m)
        return target

    def sponge_face(self) -> np.ndarray:
        return self.config.sponge.face_pose(self.pr2.tool_pose())

    def step(self) -> float:
        """Advance by one step: the arm follows its trajectory, the sponge wipes what it enters. Returns progress."""
        self.time_s += self.dt
        progress = self.pr2.advance(self.time_s)
        self._place_sponge()
        if self.table is not None:
            under = self.table.cells_under(self.sponge_face(), self.config.sponge.face_size,
                                           self.config.contact_tolerance_m)
            entered = under & ~self._cells_under_sponge   # a cell is wiped once each time the sponge comes onto it
            if entered.any():
                self.wiped_cells += int(entered.sum())
                self.changed_cells += self.table.wipe(entered)
            self._cells_under_sponge = under
        return progress

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """The head camera's RGB (uint8, with the table's image_noise_std on every channel) and depth (metres)."""
        self._refresh_table_texture()
        rgb, depth = self.world.render(self.config.camera, self.pr2.head_camera_pose(), self.config.camera_near_m,
                                       self.config.camera_far_m)
        depth[depth < self.config.camera_near_m] = np.nan
        noise_std = self.table.setup.image_noise_std if self.table is not None else 0.0
        if noise_std > 0.0:   # draws nothing otherwise, so a seed's run stays as it was without noise
            noisy = rgb + self.rng.normal(0.0, noise_std, rgb.shape)
            rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        return rgb, depth

    def close(self) -> None:
        self.world.close()


def _quaternion(rotation: np.ndarray) -> list[float]:
    from scipy.spatial.transform import Rotation
    return Rotation.from_matrix(rotation).as_quat().tolist()
