"""The simulated camera and laser against geometry we know exactly."""
import numpy as np
import pytest

from cleanbot_models.scenario import Box, Scenario, Wall
from cleanbot_sim.camera import CameraIntrinsics
from cleanbot_sim.laser import ScanGeometry
from cleanbot_sim.world import BulletWorld

# One wall whose face is the plane x = 3.0, and a pillar in front of it.
SCENE = Scenario(name="probe", description="", floor_min=(0.0, -3.0), floor_max=(3.5, 3.0),
                 walls=(Wall((3.05, -3.0), (3.05, 3.0), thickness_m=0.1, height_m=2.0),),
                 boxes=(Box("pillar", (2.0, 0.5), (0.2, 0.2, 2.0)),), robot_start=(0.5, 0.0, 0.0),
                 dirt_cell_size_m=0.1, dirt_base_rate_per_h=0.0, dirt_regions=(), initial_pollution_h=0.0)
# Optical frame at (0.5, 0, 1.0) looking along +x: z = world x, x = world -y, y = world -z.
WORLD_FROM_OPTICAL = np.array([[0, 0, 1, 0.5], [-1, 0, 0, 0.0], [0, -1, 0, 1.0], [0, 0, 0, 1.0]], dtype=float)


@pytest.fixture(scope="module")
def world():
    w = BulletWorld(SCENE, visuals=True)
    yield w
    w.close()


@pytest.mark.parametrize("intrinsics", [CameraIntrinsics.from_vertical_fov(320, 240, 50.0),
                                        CameraIntrinsics(160, 120, 150.0, 140.0, 70.0, 65.0)])
def test_back_projected_depth_lies_on_the_known_surfaces(world, intrinsics):
    world.set_robot_pose((-5.0, 0.0, 0.0))   # out of view
    _, depth = world.render(intrinsics, WORLD_FROM_OPTICAL, 0.05, 10.0)
    v, u = np.nonzero(np.isfinite(depth))
    z = depth[v, u].astype(float)
    optical = np.stack(
        [(u - intrinsics.cx) * z / intrinsics.fx, (v - intrinsics.cy) * z / intrinsics.fy, z, np.ones_like(z)]
    )
    points = (WORLD_FROM_OPTICAL @ optical)[:3].T
    on_wall = np.abs(points[:, 0] - 3.0) < 0.01
    pillar_front = (np.abs(points[:, 0] - 1.9) < 0.01) & (np.abs(points[:, 1] - 0.5) < 0.11)
    pillar_side = (np.abs(points[:, 1] - 0.4) < 0.01) & (points[:, 0] > 1.89) & (points[:, 0] < 2.11)
    on_floor = np.abs(points[:, 2]) < 0.01
    assert on_wall.mean() > 0.3 and pillar_front.sum() > 20
    assert (on_wall | pillar_front | pillar_side | on_floor).mean() > 0.995


def test_a_known_corner_projects_onto_the_depth_edge_within_a_pixel(world):
    k = CameraIntrinsics.from_vertical_fov(640, 480, 45.0)
    world.set_robot_pose((-5.0, 0.0, 0.0))
    _, depth = world.render(k, WORLD_FROM_OPTICAL, 0.05, 10.0)
    # The pillar's front-left vertical edge (x = 1.9, y = 0.6) at the camera's height.
    edge_world = np.array([1.9, 0.6, 1.0, 1.0])
    u, v = k.project((np.linalg.inv(WORLD_FROM_OPTICAL) @ edge_world)[:3])[0]
    row = depth[int(round(v))]
    on_pillar = np.abs(row - 1.4) < 0.02          # the pillar face is 1.4 m in front of the camera
    first_pillar_column = np.argmax(on_pillar)
    assert abs(first_pillar_column - u) <= 1.0


def test_scan_measures_the_distance_to_the_wall(world):
    geometry = ScanGeometry(beams=360, max_range_m=6.0, noise_sd_m=0.0)
    world.set_robot_pose((1.0, -1.5, 0.0))
    starts, ends = geometry.ray_segments(1.0, -1.5, 0.15, 0.0)
    ranges = geometry.ranges_from_hits(world.cast_rays(starts, ends), np.random.default_rng(0))
    angles = geometry.angles()
    ahead = np.argmin(np.abs(angles))
    assert ranges[ahead] == pytest.approx(2.0, abs=1e-3)   # wall face at x = 3.0
    # Every beam towards the wall that misses the pillar hits the plane x = 3: range = 2 / cos(angle).
    towards = np.abs(angles) < 0.5
    assert np.allclose(ranges[towards], 2.0 / np.cos(angles[towards]), atol=2e-3)
    assert np.isinf(ranges[np.abs(angles - np.pi / 2) < 0.05]).all()   # nothing to the left within 6 m


def test_scan_noise_has_the_configured_spread(world):
    geometry = ScanGeometry(beams=1, fov_rad=0.01, max_range_m=6.0, noise_sd_m=0.02)
    starts, ends = geometry.ray_segments(1.0, -1.5, 0.15, 0.0)
    hits = np.repeat(world.cast_rays(starts, ends), 4000)
    ranges = geometry.ranges_from_hits(hits, np.random.default_rng(1))
    assert ranges.mean() == pytest.approx(2.0, abs=0.002)
    assert ranges.std() == pytest.approx(0.02, rel=0.05)
