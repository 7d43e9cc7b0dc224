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


def _associated_folder(tmp_path, real, lines=None):
    """A TUM folder with only associate.txt (as published excerpts often are): the real frames' pairs."""
    from cleanbot_tools.tum import read_tum_folder
    folder = tmp_path / "rgbd_dataset_freiburg1_xyz_associated"
    folder.mkdir()
    for name in ("rgb", "depth"):
        (folder / name).symlink_to(real / name)
    frames = read_tum_folder(real)
    if lines is None:
        lines = ["# rgb_stamp rgb_file depth_stamp depth_file"] + [
            f"{f.stamp_s:.6f} {f.rgb_path.relative_to(real)} {f.depth_stamp_s:.6f} {f.depth_path.relative_to(real)}"
            for f in frames]
    (folder / "associate.txt").write_text("\n".join(lines) + "\n")
    return folder, frames


def test_a_folder_with_only_associate_txt_gives_the_same_frames(shared_data_dir, tmp_path):
    from cleanbot_tools.tum import is_tum_folder, read_tum_folder
    real = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    folder, frames = _associated_folder(tmp_path, real)
    assert is_tum_folder(folder) and not (folder / "rgb.txt").exists()
    associated = read_tum_folder(folder)
    assert [(f.stamp_s, f.depth_stamp_s) for f in associated] == [(f.stamp_s, f.depth_stamp_s) for f in frames]
    assert [f.rgb_path.name for f in associated] == [f.rgb_path.name for f in frames]
    assert all(f.rgb_path.is_file() and f.depth_path.is_file() for f in associated)


@pytest.mark.parametrize("bad_line, expected", [
    ("1305031102.175304 rgb/1305031102.175304.png 1305031102.160407", "line 3: expected 'rgb_stamp rgb_file "
                                                                      "depth_stamp depth_file'"),
    ("1305031102.1x rgb/a.png 1305031102.160407 depth/a.png", "line 3: expected 'rgb_stamp rgb_file"),
    ("1305031102.175304 rgb/a.png nan depth/a.png", "line 3: expected"),
    ("1305031102.160407 depth/a.png 1305031102.175304 rgb/a.png", "line 3: the depth image comes first"),
])
def test_a_malformed_associate_line_names_file_and_line(tmp_path, bad_line, expected):
    from cleanbot_tools.tum import read_tum_folder
    (tmp_path / "associate.txt").write_text(
        "# rgb depth\n1305031102.1 rgb/1.png 1305031102.11 depth/1.png\n" + bad_line + "\n")
    with pytest.raises(TumFormatError, match=f"associate.txt {expected}"):
        read_tum_folder(tmp_path)


def test_a_folder_without_lists_or_associate_txt_says_what_it_looked_for(tmp_path):
    from cleanbot_tools.tum import is_tum_folder, read_tum_folder
    (tmp_path / "rgb.txt").write_text("1.0 rgb/1.png\n")
    assert not is_tum_folder(tmp_path)
    with pytest.raises(TumFormatError, match="depth.txt is missing, and there is no associate.txt"):
        read_tum_folder(tmp_path)


def test_depth_pngs_are_divided_by_the_camera_s_depth_scale(tmp_path):
    import cv2

    from cleanbot_tools.tum import load_depth
    cv2.imwrite(str(tmp_path / "d.png"), np.array([[0, 5000, 5208, 10416]], np.uint16))
    assert np.isnan(load_depth(tmp_path / "d.png")[0, 0])
    assert load_depth(tmp_path / "d.png")[0, 1] == 1.0    # TUM's documented 5000 by default
    np.testing.assert_allclose(load_depth(tmp_path / "d.png", 5208.0)[0, 1:], [5000 / 5208, 1.0, 2.0], rtol=1e-6)
    for scale in (0.0, -5000.0, float("nan"), "x"):
        with pytest.raises(TumFormatError, match="depth scale must be a positive number"):
            load_depth(tmp_path / "d.png", scale)
