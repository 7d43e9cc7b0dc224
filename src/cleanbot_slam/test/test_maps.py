"""Maps from 20 real TUM frames at their ground-truth poses: files written and non-empty; the OctoMap has the desk
surface occupied and the space in front of the camera free."""
import numpy as np
import pytest

from cleanbot_slam.evaluation import associate
from cleanbot_slam.frontend import PinholeIntrinsics
from cleanbot_slam.maps import (frame_points, occupancy_at, octomap, point_cloud, tsdf_mesh, write_mesh, write_octomap,
                                write_point_cloud)
from cleanbot_slam.tum import load_depth, load_rgb, read_tum_folder, read_tum_trajectory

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
