import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cleanbot_tools.tum import TumFormatError, read_tum_trajectory, write_tum_trajectory


def test_trajectory_round_trips_through_a_tum_file(tmp_path):
    rng = np.random.default_rng(0)
    poses = np.tile(np.eye(4), (5, 1, 1))
    poses[:, :3, :3] = Rotation.random(5, random_state=1).as_matrix()
    poses[:, :3, 3] = rng.normal(size=(5, 3))
    stamps = np.array([3.0, 1.0, 2.0, 5.0, 4.0])
    write_tum_trajectory(tmp_path / "t.txt", stamps, poses)
    read_stamps, read_poses = read_tum_trajectory(tmp_path / "t.txt")
    order = np.argsort(stamps)
    assert np.allclose(read_stamps, stamps[order])
    assert np.allclose(read_poses, poses[order], atol=1e-5)


def test_malformed_line_names_file_and_line(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("# header\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n")
    with pytest.raises(TumFormatError, match=r"bad.txt line 3: expected 'timestamp tx ty tz qx qy qz qw'"):
        read_tum_trajectory(path)


def test_zero_quaternion_is_rejected(tmp_path):
    path = tmp_path / "zero.txt"
    path.write_text("1.0 0 0 0 0 0 0 0\n")
    with pytest.raises(TumFormatError, match="zero quaternion"):
        read_tum_trajectory(path)


def test_the_real_tum_ground_truth_is_read(shared_data_dir):
    stamps, poses = read_tum_trajectory(
        shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100" / "groundtruth.txt"
    )
    assert len(stamps) > 100 and np.all(np.diff(stamps) > 0)
    assert np.allclose(np.linalg.det(poses[:, :3, :3]), 1.0)


def test_the_tum_folder_pairs_each_colour_frame_with_its_depth(shared_data_dir):
    from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder
    frames = read_tum_folder(shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100")
    assert len(frames) >= 95
    assert all(abs(f.stamp_s - f.depth_stamp_s) < 0.02 for f in frames)
    rgb, depth = load_rgb(frames[0].rgb_path), load_depth(frames[0].depth_path)
    assert rgb.shape == (480, 640, 3) and depth.shape == (480, 640) and depth.dtype == np.float32
    assert 0.4 < np.nanmedian(depth) < 3.0


def test_a_malformed_file_list_line_names_file_and_line(tmp_path):
    from cleanbot_tools.tum import read_file_list
    (tmp_path / "rgb.txt").write_text("# color images\n1.0 rgb/1.png\nbroken\n")
    with pytest.raises(TumFormatError, match=r"rgb.txt line 3: expected 'timestamp filename'"):
        read_file_list(tmp_path / "rgb.txt")


def test_a_folder_without_lists_is_rejected(tmp_path):
    from cleanbot_tools.tum import read_tum_folder
    with pytest.raises(TumFormatError, match="depth.txt is missing|rgb.txt is missing"):
        read_tum_folder(tmp_path)
