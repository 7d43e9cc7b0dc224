"""Maps from 20 real TUM frames at their ground-truth poses: files written and non-empty; the OctoMap has the desk
surface occupied and the space in front of the camera free."""
import numpy as np
import pytest

from cleanbot_slam.frontend import PinholeIntrinsics
from cleanbot_slam.maps import (
    frame_points,
    occupancy_at,
    octomap,
    point_cloud,
    tsdf_mesh,
    write_mesh,
    write_octomap,
    write_point_cloud,
)
from cleanbot_tools.tum import associate, load_depth, load_rgb, read_tum_folder, read_tum_trajectory

FR1 = PinholeIntrinsics(517.306408, 516.469215, 318.643040, 255.313989)


@pytest.fixture(scope="module")
def frames_and_poses(shared_data_dir):
    folder = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    frames = read_tum_folder(folder)[:20:2]
    stamps, poses = read_tum_trajectory(folder / "groundtruth.txt")
    pairs = associate([f.depth_stamp_s for f in frames], stamps, 0.02)
    data = [(load_rgb(frames[i].rgb_path), load_depth(frames[i].depth_path)) for i, _ in pairs]
    return data, [poses[j] for _, j in pairs]


def test_point_cloud_octomap_and_mesh_files_are_written(frames_and_poses, tmp_path):
    import open3d as o3d
    frames, poses = frames_and_poses
    cloud = point_cloud(frames, poses, FR1, voxel_m=0.01)
    write_point_cloud(cloud, tmp_path / "cloud.ply")
    assert len(o3d.io.read_point_cloud(str(tmp_path / "cloud.ply")).points) > 10000
    write_octomap(octomap(frames, poses, FR1), tmp_path / "map.bt")
    assert (tmp_path / "map.bt").stat().st_size > 10000
    mesh = tsdf_mesh(frames, poses, FR1)
    write_mesh(mesh, tmp_path / "mesh.ply")
    assert len(o3d.io.read_triangle_mesh(str(tmp_path / "mesh.ply")).triangles) > 1000
    with pytest.raises(ValueError, match=".bt"):
        write_octomap(octomap(frames[:1], poses[:1], FR1), tmp_path / "map.txt")


def test_octomap_has_the_desk_occupied_and_the_space_before_the_camera_free(frames_and_poses):
    frames, poses = frames_and_poses
    tree = octomap(frames, poses, FR1, resolution_m=0.02)
    rgb, depth = frames[0]
    points, _ = frame_points(depth, rgb, FR1, stride=1)
    # The surface the camera looks at, near the image centre, and the point half-way to it.
    centre = points[np.argmin(np.hypot(points[:, 0], points[:, 1]))]
    surface = poses[0][:3, :3] @ centre + poses[0][:3, 3]
    camera = poses[0][:3, 3]
    assert occupancy_at(tree, surface) == "occupied"
    assert occupancy_at(tree, camera + 0.5 * (surface - camera)) == "free"


def test_occupancy_grid_projects_the_height_band_of_a_ray_cast_wall(tmp_path):
    """A wall 2 m ahead seen from a camera 0.3 m above the floor: the wall's cells are occupied, the cells the
    rays crossed are free, the cells behind the wall unknown; the PGM/YAML pair is the map_server format."""
    import octomap as om

    from cleanbot_models.occupancy_map_file import FREE, OCCUPIED, UNKNOWN, read_occupancy_grid, write_occupancy_grid
    from cleanbot_slam.maps import occupancy_grid
    tree = om.OcTree(0.05)
    ys, zs = np.meshgrid(np.linspace(-0.5, 0.5, 41), np.linspace(0.1, 0.6, 21))
    wall = np.stack([np.full(ys.size, 2.0), ys.ravel(), zs.ravel()], axis=1)
    tree.insertPointCloud(wall, np.array([0.0, 0.0, 0.3]), maxrange=5.0)
    tree.updateInnerOccupancy()
    grid, origin = occupancy_grid(tree, 0.05, 0.05, 0.5)

    def cell(x, y):
        return grid[int((y - origin[1]) / 0.05), int((x - origin[0]) / 0.05)]

    assert cell(2.01, 0.0) == OCCUPIED and cell(2.01, 0.4) == OCCUPIED
    assert cell(1.0, 0.0) == FREE and cell(0.3, 0.02) == FREE
    assert grid.max() == OCCUPIED and (grid == UNKNOWN).any()
    assert occupancy_grid(tree, 0.05, 3.0, 4.0)[0].size == 0       # nothing in that band
    with pytest.raises(ValueError, match="max_z_m"):
        occupancy_grid(tree, 0.05, 0.5, 0.1)
    write_occupancy_grid(grid, origin, 0.05, tmp_path / "map.yaml")
    header = (tmp_path / "map.pgm").read_bytes()[:20].split(b"\n")
    assert header[0] == b"P5" and header[1] == f"{grid.shape[1]} {grid.shape[0]}".encode()
    assert "image: map.pgm" in (tmp_path / "map.yaml").read_text()
    geometry, cells = read_occupancy_grid(tmp_path / "map.yaml")       # what a scenario's robot_map reads
    np.testing.assert_array_equal(cells, grid)
    assert (geometry.origin_x_m, geometry.origin_y_m, geometry.resolution_m) == (*origin, 0.05)
    with pytest.raises(ValueError, match=".yaml"):
        write_occupancy_grid(grid, origin, 0.05, tmp_path / "map.png")


def test_the_floor_is_not_an_obstacle_when_its_voxels_end_at_the_band():
    """Voxels of 5 cm on a floor at z = 0 end exactly at the band's 5 cm floor: they are floor, not obstacles."""
    import octomap as om

    from cleanbot_slam.maps import OCCUPIED, occupancy_grid
    tree = om.OcTree(0.05)
    xs, ys = np.meshgrid(np.linspace(0.5, 2.0, 31), np.linspace(-0.5, 0.5, 21))
    floor = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.01)], axis=1)
    tree.insertPointCloud(floor, np.array([0.0, 0.0, 0.3]), maxrange=5.0)
    tree.updateInnerOccupancy()
    grid, _ = occupancy_grid(tree, 0.05, 0.05, 0.5)
    assert not (grid == OCCUPIED).any()


def test_each_frame_is_back_projected_with_its_own_intrinsics():
    # map_builder keeps the camera each frame came with: a camera_info that changes applies to the frames after it.
    depth = np.full((12, 16), 2.0, np.float32)
    rgb = np.zeros((12, 16, 3), np.uint8)
    narrow, wide = PinholeIntrinsics(20.0, 20.0, 7.5, 5.5), PinholeIntrinsics(10.0, 10.0, 7.5, 5.5)
    both = np.asarray(point_cloud([(rgb, depth)] * 2, [np.eye(4)] * 2, [narrow, wide], voxel_m=0.001, stride=1).points)
    alone = np.asarray(point_cloud([(rgb, depth)], [np.eye(4)], wide, voxel_m=0.001, stride=1).points)
    assert np.abs(both[:, 0]).max() == pytest.approx(np.abs(alone[:, 0]).max())   # the wide camera's extent
    assert len(both) == 2 * len(alone)
    with pytest.raises(ValueError, match="1 intrinsics for 2 frames"):
        point_cloud([(rgb, depth)] * 2, [np.eye(4)] * 2, [narrow])
