"""Surface patches by RANSAC planes and greedy set cover (Sec. 4.1.1, Algorithm 3) on real scenario clouds."""
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

from cleanbot_coverage.arm_kinematics import Pr2RightArm
from cleanbot_coverage.surface_patches import (
    PatchParameters,
    greedy_set_cover,
    read_point_cloud,
    surface_patches,
)
from cleanbot_models.planes import fit_plane_ransac
from cleanbot_models.scenario import load_scenario
from cleanbot_sim.object_scanner import sample_object_cloud

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"


@pytest.fixture(scope="module")
def scene():
    scenario = load_scenario("objects", [CONFIG])
    setup = scenario.pr2
    viewpoint = Pr2RightArm(setup.base_xy_yaw, setup.torso_m).head_camera_position(setup.head_pan_tilt)
    return scenario, viewpoint


@pytest.fixture(scope="module")
def chair(scene):
    scenario, viewpoint = scene
    cloud = sample_object_cloud(scenario, "chair", viewpoint, spacing_m=0.015)
    return cloud, surface_patches(cloud, viewpoint, rng=np.random.default_rng(0))


def _check_cover(patches, parameters=PatchParameters()):
    covered = np.zeros(len(patches.points), bool)
    for centre, normal, members in zip(patches.centres, patches.normals, patches.members):
        covered[members] = True
        distances = np.abs((patches.points[members] - centre) @ normal)
        assert distances.max() < parameters.inlier_distance_m
        assert np.linalg.norm(patches.points[members] - patches.points[members].mean(axis=0), axis=1).max() \
            <= 2 * parameters.epsilon_m + 1e-9
    return covered


@pytest.mark.parametrize("object_name", ["chair", "toy_car"])
def test_patches_cover_every_point_of_the_scenario_objects(scene, object_name):
    scenario, viewpoint = scene
    cloud = sample_object_cloud(scenario, object_name, viewpoint, spacing_m=0.015)
    patches = surface_patches(cloud, viewpoint, rng=np.random.default_rng(0))
    covered = _check_cover(patches)
    assert covered.all() and len(patches.uncovered) == 0
    # Far fewer patches than points: the set cover is what keeps the planning problem small.
    assert len(patches) < len(cloud) / 5


def test_normals_point_at_the_viewpoint_and_are_unit(chair, scene):
    _, patches = chair
    _, viewpoint = scene
    np.testing.assert_allclose(np.linalg.norm(patches.normals, axis=1), 1.0, atol=1e-9)
    assert np.all(np.einsum("ij,ij->i", patches.normals, viewpoint - patches.centres) > 0)
    # The seat top's patches face up (the seat is the chair's largest face seen from the head).
    seat_top = np.abs(patches.centres[:, 2] - 0.55) < 1e-3
    assert seat_top.sum() > 5
    np.testing.assert_allclose(patches.normals[seat_top], np.tile([0, 0, 1.0], (seat_top.sum(), 1)), atol=1e-6)


def test_same_seed_gives_the_same_patches(chair, scene):
    cloud, patches = chair
    _, viewpoint = scene
    again = surface_patches(cloud, viewpoint, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(patches.seed_points, again.seed_points)
    np.testing.assert_array_equal(patches.centres, again.centres)


def test_ransac_recovers_a_tilted_plane_through_noise_and_outliers():
    rng = np.random.default_rng(7)
    normal = np.array([0.2, -0.3, 0.93])
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    uv = rng.uniform(-0.03, 0.03, (120, 2))
    plane = np.array([0.4, -0.2, 0.7]) + uv @ np.vstack([u, v]) + rng.normal(0, 0.0008, (120, 1)) * normal
    outliers = np.array([0.4, -0.2, 0.7]) + rng.uniform(-0.03, 0.03, (30, 3)) + 0.02 * normal
    centroid, fitted, inliers = fit_plane_ransac(np.vstack([plane, outliers]), 0.004, 64, rng)
    assert np.degrees(np.arccos(abs(fitted @ normal))) < 1.0
    assert inliers[:120].mean() > 0.97 and inliers[120:].mean() < 0.2
    assert abs((centroid - plane.mean(axis=0)) @ normal) < 0.001


def test_greedy_set_cover_takes_the_largest_set_first_and_covers_the_universe():
    sets = [np.array([0, 1, 2, 3]), np.array([3, 4]), np.array([4, 5]), np.array([0, 5]), np.array([1, 2])]
    for seed in range(5):
        chosen = greedy_set_cover(sets, 6, np.random.default_rng(seed))
        assert chosen[0] == 0
        assert set(np.concatenate([sets[i] for i in chosen])) == set(range(6))
        assert len(chosen) == 2   # after {0..3}, {4, 5} is the unique best
    # Ties are broken at random: two equal sets, both chosen first under some seed.
    firsts = {greedy_set_cover([np.array([0, 1]), np.array([2, 3])], 4, np.random.default_rng(s))[0] for s in range(20)}
    assert firsts == {0, 1}


def test_greedy_cover_is_close_to_the_optimum_on_small_instances():
    rng = np.random.default_rng(11)
    for _ in range(20):
        sets = [np.unique(rng.integers(0, 10, rng.integers(1, 5))) for _ in range(8)]
        universe = np.unique(np.concatenate(sets))
        chosen = greedy_set_cover(sets, 10, rng)
        assert set(np.concatenate([sets[i] for i in chosen])) == set(universe)
        optimum = next(k for k in range(1, 9) for combo in combinations(range(8), k)
                       if set(np.concatenate([sets[i] for i in combo])) == set(universe))
        harmonic = sum(1 / j for j in range(1, max(len(s) for s in sets) + 1))
        assert len(chosen) <= optimum * harmonic + 1e-9   # Chvatal's bound, H(largest set)


def test_a_curved_surface_tighter_than_the_rmse_threshold_has_no_valid_patch():
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(400, 3))
    sphere = 0.02 * directions / np.linalg.norm(directions, axis=1, keepdims=True)   # 2 cm ball, 3 cm epsilon
    with pytest.raises(ValueError, match="no valid patch in a cloud of 400 points"):
        surface_patches(sphere, [1, 0, 0], PatchParameters(inlier_distance_m=0.05, max_rmse_m=0.002))


def test_bad_clouds_get_clear_errors():
    with pytest.raises(ValueError, match="empty"):
        surface_patches(np.empty((0, 3)), [0, 0, 1])
    with pytest.raises(ValueError, match="single point"):
        surface_patches([[0.0, 0.0, 0.0]], [0, 0, 1])
    with pytest.raises(ValueError, match=r"single point \(after dropping 2 NaN points\)"):
        surface_patches([[0.0, 0.0, 0.0], [np.nan, 0, 0], [0, np.inf, 0]], [0, 0, 1])
    with pytest.raises(ValueError, match="every one of the 2 points has NaN"):
        surface_patches(np.full((2, 3), np.nan), [0, 0, 1])
    with pytest.raises(ValueError, match="N x 3 array"):
        surface_patches(np.zeros((4, 2)), [0, 0, 1])
    sparse_points = np.arange(30, dtype=float).reshape(10, 3)   # 1.7 m apart: no neighbourhood holds 5 points
    with pytest.raises(ValueError, match=r"no valid patch in a cloud of 10 points \(1 NaN points dropped\)"):
        surface_patches(np.vstack([sparse_points, [np.nan] * 3]), [0, 0, 1])


def test_nan_points_are_dropped_and_counted():
    grid = np.stack(np.meshgrid(np.linspace(0, 0.1, 11), np.linspace(0, 0.1, 11)), -1).reshape(-1, 2)
    plane = np.column_stack([grid, np.zeros(len(grid))])
    cloud = np.vstack([plane, np.full((7, 3), np.nan)])
    patches = surface_patches(cloud, [0.05, 0.05, 1.0])
    assert patches.dropped_nan_points == 7 and len(patches.points) == len(plane)
    assert len(patches.uncovered) == 0
    np.testing.assert_allclose(np.abs(patches.normals[:, 2]), 1.0)


def test_a_ply_file_is_read_through_open3d(tmp_path, chair):
    import open3d as o3d
    cloud, _ = chair
    path = tmp_path / "chair.ply"
    o3d.io.write_point_cloud(str(path), o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud)))
    np.testing.assert_allclose(read_point_cloud(path), cloud, atol=1e-6)
    with pytest.raises(ValueError, match="does not exist"):
        read_point_cloud(tmp_path / "missing.ply")
    (tmp_path / "empty.ply").write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                                        "property float y\nproperty float z\nend_header\n")
    with pytest.raises(ValueError, match="holds no points"):
        read_point_cloud(tmp_path / "empty.ply")


def test_a_npy_file_is_read_exactly_and_a_malformed_one_is_refused(tmp_path, chair):
    cloud, _ = chair
    np.save(tmp_path / "chair.npy", cloud)
    assert np.array_equal(read_point_cloud(tmp_path / "chair.npy"), cloud)
    np.save(tmp_path / "flat.npy", cloud[:, :2])
    with pytest.raises(ValueError, match=r"shape \(\d+, 2\), expected N x 3"):
        read_point_cloud(tmp_path / "flat.npy")
    np.save(tmp_path / "none.npy", np.empty((0, 3)))
    with pytest.raises(ValueError, match="holds no points"):
        read_point_cloud(tmp_path / "none.npy")
    (tmp_path / "text.npy").write_text("0 0 0\n")
    with pytest.raises(ValueError, match="is not a NumPy array file"):
        read_point_cloud(tmp_path / "text.npy")
