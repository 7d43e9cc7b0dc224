"""The frontend on real TUM frames: consecutive frames match with many inliers and a motion like the truth's."""
import numpy as np
import pytest

from cleanbot_slam.evaluation import absolute_trajectory_error
from cleanbot_slam.frontend import FrontendConfig, PinholeIntrinsics, RgbdFrontend
from cleanbot_slam.offline import run_tum_folder
from cleanbot_slam.pose_graph import KIND_VISUAL
from cleanbot_tools.tum import load_depth, load_rgb, read_tum_folder, read_tum_trajectory

FR1 = PinholeIntrinsics(517.306408, 516.469215, 318.643040, 255.313989)


@pytest.fixture(scope="module")
def folder(shared_data_dir):
    return shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"


def test_consecutive_real_frames_give_visual_edges_with_many_inliers(folder):
    frames = read_tum_folder(folder)[:4]
    frontend = RgbdFrontend(FR1, FrontendConfig())
    try:
        results = [frontend.add_frame(f.depth_stamp_s, load_rgb(f.rgb_path), load_depth(f.depth_path)) for f in frames]
    finally:
        frontend.close()
    assert results[0].edges == [] and np.allclose(results[0].initial_pose, np.eye(4))
    for result in results[1:]:
        to_previous = [e for e in result.edges if e.from_id == result.index - 1]
        assert to_previous and to_previous[0].kind == KIND_VISUAL and to_previous[0].inlier_count > 100
        assert np.linalg.norm(to_previous[0].relative[:3, 3]) < 0.05   # fr1/xyz moves about 1 cm per frame


def test_bad_images_are_clear_errors(folder):
    frontend = RgbdFrontend(FR1)
    try:
        with pytest.raises(ValueError, match="differ in size"):
            frontend.add_frame(0.0, np.zeros((480, 640, 3), np.uint8), np.zeros((240, 320), np.float32))
        # Depth all NaN: no 3D points, so the frame is tied to its predecessor by a weak identity edge.
        frontend.add_frame(0.0, load_rgb(read_tum_folder(folder)[0].rgb_path), np.full((480, 640), np.nan, np.float32))
        result = frontend.add_frame(
            0.1, load_rgb(read_tum_folder(folder)[1].rgb_path), np.full((480, 640), np.nan, np.float32)
        )
        assert result.keypoints == 0 and [e.kind for e in result.edges] == [2]
    finally:
        frontend.close()


def test_offline_slam_on_the_first_30_real_frames_tracks_the_camera(folder):
    result = run_tum_folder(folder, FR1, FrontendConfig(), "huber", 1.0, max_frames=30)
    ate = absolute_trajectory_error(*read_tum_trajectory(folder / "groundtruth.txt"), result.stamps, result.poses)
    assert ate.pairs >= 28 and ate.rmse_m < 0.03


def _edges_of_the_first_frames(folder, count: int, config: FrontendConfig):
    frames = read_tum_folder(folder)[:count]
    frontend = RgbdFrontend(FR1, config)
    try:
        results = [frontend.add_frame(f.depth_stamp_s, load_rgb(f.rgb_path), load_depth(f.depth_path)) for f in frames]
    finally:
        frontend.close()
    return [[(e.from_id, e.to_id, e.kind, e.inlier_count, e.relative, e.information) for e in r.edges]
            for r in results], [r.initial_pose for r in results]


def _assert_bit_identical(a, b):
    (edges_a, poses_a), (edges_b, poses_b) = a, b
    assert [[e[:4] for e in frame] for frame in edges_a] == [[e[:4] for e in frame] for frame in edges_b]
    for frame_a, frame_b in zip(edges_a, edges_b):
        for edge_a, edge_b in zip(frame_a, frame_b):
            assert np.array_equal(edge_a[4], edge_b[4]) and np.array_equal(edge_a[5], edge_b[5]), edge_a[:2]
    assert all(np.array_equal(p, q) for p, q in zip(poses_a, poses_b))


@pytest.mark.parametrize("feature_type", ["orb", "sift"])
def test_the_same_seed_gives_bit_identical_edges_with_one_or_three_matching_workers(folder, feature_type):
    # Issue 13 item 9: the matcher's FLANN indices (LSH hash tables, randomised KD-trees) drew from OpenCV's
    # per-thread random generator, so which worker built a frame's index changed the matches.
    count = 8 if feature_type == "orb" else 5
    one = _edges_of_the_first_frames(folder, count, FrontendConfig(feature_type=feature_type, workers=1, seed=3))
    three = _edges_of_the_first_frames(folder, count, FrontendConfig(feature_type=feature_type, workers=3, seed=3))
    _assert_bit_identical(one, three)
