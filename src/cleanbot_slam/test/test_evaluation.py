import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cleanbot_slam.evaluation import absolute_trajectory_error, align_rigid, relative_pose_error
from cleanbot_tools.tum import associate, read_tum_trajectory


def test_ate_of_the_rgbdslam_reference_matches_the_benchmark(shared_data_dir):
    """0.01347 m over the whole fr1/xyz (786 pairs), as the TUM tool and evo report."""
    gt = read_tum_trajectory(shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100" / "groundtruth.txt")
    est = read_tum_trajectory(shared_data_dir / "tum" / "reference" / "freiburg1_xyz-rgbdslam.txt")
    result = absolute_trajectory_error(*gt, *est)
    assert result.rmse_m == pytest.approx(0.01347, abs=1e-5)
    assert result.pairs == 786


def test_ate_over_the_span_of_the_100_frames(shared_data_dir):
    folder = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    gt = read_tum_trajectory(folder / "groundtruth.txt")
    stamps, poses = read_tum_trajectory(shared_data_dir / "tum" / "reference" / "freiburg1_xyz-rgbdslam.txt")
    rgb = [float(line.split()[0]) for line in (folder / "rgb.txt").read_text().splitlines() if not line.startswith("#")]
    span = (stamps >= rgb[0] - 0.02) & (stamps <= rgb[-1] + 0.02)
    result = absolute_trajectory_error(*gt, stamps[span], poses[span])
    assert result.rmse_m == pytest.approx(0.01408, abs=1e-5)
    assert result.pairs == 95


def test_alignment_recovers_a_known_rigid_motion():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(50, 3))
    rotation = Rotation.random(random_state=3).as_matrix()
    rotation_found, translation_found = align_rigid(points, points @ rotation.T + [1.0, -2.0, 0.5])
    assert np.allclose(rotation_found, rotation) and np.allclose(translation_found, [1.0, -2.0, 0.5])


def test_association_takes_closest_pairs_first_and_each_stamp_once():
    pairs = associate([0.0, 0.03, 0.05, 1.0], [0.01, 0.045, 2.0], max_difference=0.02)
    assert pairs.tolist() == [[0, 0], [2, 1]]


def test_rpe_is_zero_for_a_rigidly_moved_copy_and_sees_a_drift():
    t = np.arange(0, 5, 0.1)
    poses = np.tile(np.eye(4), (len(t), 1, 1))
    poses[:, 0, 3] = t
    moved = np.einsum(
        "ij,njk->nik",
        np.block(
            [
                [Rotation.from_euler("z", 30, degrees=True).as_matrix(), np.ones((3, 1))],
                [np.zeros((1, 3)), np.ones((1, 1))],
            ]
        ),
        poses,
    )
    assert relative_pose_error(t, poses, t, moved).translation_rmse_m == pytest.approx(0.0, abs=1e-9)
    drifting = poses.copy()
    drifting[:, 0, 3] *= 1.1   # 10 % too far: 0.1 m per 1 m travelled in 1 s
    assert relative_pose_error(t, poses, t, drifting).translation_rmse_m == pytest.approx(0.1, rel=1e-6)
